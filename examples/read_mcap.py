"""A run's recording read with the plain ``mcap`` library and its protobuf decoder, as
any program outside wormfield would (the schemas travel in the file: logs/SCHEMA.md):
the topics and their message counts, the metadata, and the centre of mass's path from
``/metrics``.

    python examples/read_mcap.py RUN.mcap
"""

import argparse
import collections
import json

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("mcap", help="a run's recording (wormfield run --out RUN.mcap)")
args = ap.parse_args()

counts = collections.Counter()
path = []
with open(args.mcap, "rb") as fh:
    reader = make_reader(fh, decoder_factories=[DecoderFactory()])
    for metadata in reader.iter_metadata():
        if metadata.name == "run":
            print("run:", json.dumps(dict(metadata.metadata)))
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        counts[channel.topic] += 1
        if channel.topic == "/metrics":
            path.append((decoded.t, decoded.com_x, decoded.com_y))
for topic, n in sorted(counts.items()):
    print(f"{topic:32s} {n:5d} messages")
(t0, x0, y0), (t1, x1, y1) = path[0], path[-1]
print(f"centre of mass: ({x0:.3f}, {y0:.3f}) m at t = {t0:.1f} s -> ({x1:.3f}, {y1:.3f}) m at t = {t1:.1f} s")
