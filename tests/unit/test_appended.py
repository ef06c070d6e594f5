"""The appended files' rule (experiments/appended.py): a line is whole when its line end
reached the file; the torn tail is found and dropped, whole lines are untouched."""

from wormfield.experiments.appended import drop_torn_tail, torn_tail


def test_a_file_that_ends_whole_has_no_torn_tail(tmp_path):
    p = tmp_path / "rows"
    assert torn_tail(str(p)) == b""  # absent
    p.write_bytes(b"")
    assert torn_tail(str(p)) == b""
    p.write_bytes(b"a,b\r\n1,2\r\n")
    assert torn_tail(str(p)) == b"" and drop_torn_tail(str(p)) == 0 and p.read_bytes() == b"a,b\r\n1,2\r\n"


def test_the_torn_tail_is_dropped_and_reported(tmp_path):
    p, said = tmp_path / "rows", []
    p.write_bytes(b'{"key": 1}\n{"key": 2}\n{"ke')
    assert drop_torn_tail(str(p), said.append) == 4
    assert p.read_bytes() == b'{"key": 1}\n{"key": 2}\n' and "cut short" in said[0] and "4 bytes" in said[0]


def test_a_file_of_one_torn_line_is_emptied_and_a_long_one_found_across_blocks(tmp_path):
    p = tmp_path / "rows"
    p.write_bytes(b"x" * 10)
    assert drop_torn_tail(str(p)) == 10 and p.read_bytes() == b""
    p.write_bytes(b"head\n" + b"y" * 200_000)  # longer than the backward read's block
    assert torn_tail(str(p)) == b"y" * 200_000
