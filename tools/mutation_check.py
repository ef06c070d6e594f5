"""Planted bugs, each of which some test must catch (a mutation check of the modules the
tests stand guard over).

    python tools/mutation_check.py [--only NAME ...] [--list]

Each mutation replaces one piece of source text in the working tree, runs the tests
named for it (``python -m pytest -x -q TESTS``) and puts the file back, whatever
happens; a mutation is "caught" when those tests fail. It refuses to run where a file
to mutate has uncommitted changes (its restoring would lose them). Rerun it after a
change to the named modules; a mutation whose text is no longer found is reported, so
the list follows the code. Prints a table and exits 1 if any bug walks through.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# name: (file, text, replacement, tests that must catch it)
MUTATIONS = {
    "kinetic friction's sign": (
        "mechanics/body.py", "p -= slip * ti.min(mu_k * mult * dn / lt, 1.0)",
        "p += slip * ti.min(mu_k * mult * dn / lt, 1.0)", ["tests/physics/test_friction.py"]),
    "forward and backward friction swapped": (
        "mechanics/body.py", "m_ax = fwd if along > 0 else bwd", "m_ax = bwd if along > 0 else fwd",
        ["tests/physics/test_friction.py"]),
    "a soft spring's far end moved by the near end's inverse mass": (
        "mechanics/body.py", "self.x[b, j] = self.x[b, j] - self.inv_mass[j] * corr",
        "self.x[b, j] = self.x[b, j] - self.inv_mass[i] * corr",
        ["tests/physics/test_body.py::test_momentum_is_conserved_without_gravity_and_contact"]),
    "the damping impulse shared equally whatever the masses": (
        "mechanics/body.py", "self.v[b, j] = self.v[b, j] + (self.inv_mass[j] * dv) * n",
        "self.v[b, j] = self.v[b, j] + (self.inv_mass[i] * dv) * n",
        ["tests/physics/test_body.py::test_momentum_is_conserved_without_gravity_and_contact"]),
    "the wide schedule's damping gathered with end 1's sign flipped": (
        "mechanics/body_wide.py", "                    v = v + impulse", "                    v = v - impulse",
        ["tests/physics/test_body_wide.py"]),
    "a ring's arcs touching one after another, each reading the last one's correction": (
        "mechanics/body.py",
        "            if found and depth > best_depth:\n"
        "                best_i, best_depth, best_wi, best_wj, best_p, best_n = i, depth, wi, wj, p, n\n",
        "            if found:\n"
        "                self._arc_contact(b, i, self._next_in_ring(i), wi, wj, p, n, depth, dt, mu_s, mu_k, fwd,\n"
        "                                  bwd, side)\n",
        ["tests/unit/test_mechanics_units.py::test_a_ring_sliding_with_its_lowest_point_beside_a_node_touches_the_ground_once",
         "tests/physics/test_closed_loop.py::test_on_mirrored_rough_ground_the_closed_loop_runs_as_the_mirror_image"]),
    "the head's reflex reading a face that looks ahead, not back": (
        "sensors/head.py", "along < -FACING_BACK * size", "along > FACING_BACK * size",
        ["tests/unit/test_head_reflex.py"]),
    "the head's reflex pitching the head down": (
        "sensors/head.py", "pitch=float(np.clip(s[\"pitch\"] + e, -1.0, 1.0))",
        "pitch=float(np.clip(s[\"pitch\"] - e, -1.0, 1.0))",
        ["tests/unit/test_head_reflex.py", "tests/physics/test_closed_loop.py::test_the_head_pitch_reflex_gets_the_feedback_worm_onto_the_10_cm_step"]),
    "a fiber colour left out of the wide schedule's sweep": (
        "mechanics/body_wide.py", "for colour in ti.static(range(len(self.colour_spans))):",
        "for colour in ti.static(range(len(self.colour_spans) - 1)):", ["tests/physics/test_body_wide.py"]),
    "the fibers left in the lattice's order, not by colour": (
        "mechanics/geometry.py", "    rows[first:], spring_frac[first:] = rows[by_colour], spring_frac[by_colour]\n", "",
        ["tests/physics/test_body_wide.py"]),
    "the payload on the top instead of the belly": (
        "mechanics/geometry.py", "depth = np.maximum(-np.sin(node_angles(p)), 0.0)",
        "depth = np.maximum(np.sin(node_angles(p)), 0.0)",
        ["tests/physics/test_body.py::test_a_payload_on_the_belly_gives_the_round_tube_the_roll_stiffness_of_a_weeble"]),
    "the shifted inhibition read one cell off": (
        "fields/field.py", "self._ci(g, 0, b, i + 2 * d, j)", "self._ci(g, 0, b, i + 2 * d + 1, j)",
        ["tests/unit/test_field_vs_reference.py"]),
    "the Ia injection's sign": (
        "sensors/feedback.py", 'ia = p.strain_Ia * maps["axial_strain"]', 'ia = -p.strain_Ia * maps["axial_strain"]',
        ["tests/unit/test_sensors.py"]),
    "contact read as strain for Ip": (
        "sensors/feedback.py", 'p.contact_Ip * maps["contact"]', 'p.contact_Ip * maps["axial_strain"]',
        ["tests/unit/test_sensors.py"]),
    "the delay one step short": (
        "sensors/feedback.py", "if len(self.queue) <= self.delay_steps:", "if len(self.queue) < self.delay_steps:",
        ["tests/unit/test_sensors.py"]),
    "the end rings' strain not copied": (
        "mechanics/observe.py", "    e[:, 0], e[:, -1] = e[:, 1], e[:, -2]\n", "",
        ["tests/unit/test_sensors.py"]),
    "the sections' strain read off the surface springs": (
        "mechanics/observe.py", "return np.linalg.norm(np.diff(c, axis=1), axis=-1) / g.params.ring_spacing - 1.0",
        "return axial_strain(g, x).mean(axis=2)[:, 1:]",
        ["tests/unit/test_sensors.py::test_the_sections_strain_is_along_the_body_where_the_surface_springs_read_more"]),
    "a ring's touch held to nine tenths of its slip (a creeping anchor)": (
        "mechanics/body.py", "held = slip  # static: the point held where it was (tangentially)",
        "held = 0.9 * slip  # static: the point held where it was (tangentially)",
        ["tests/physics/test_body.py::test_the_crawl_falls_short_of_eq_3_by_the_strain_it_stands_on_and_no_more"]),
    "a GPU's readout writes the circumferential command into the longitudinal one": (
        "wormfield/coupling.py", "            self.body.cmd_c[b, k, s] = c\n            self.body.cmd_l[b, k, s] = l\n",
        "            self.body.cmd_c[b, k, s] = c\n            self.body.cmd_l[b, k, s] = c\n",
        ["tests/unit/test_mechanics_units.py::test_grid_maps_preserve_constants_and_agree_with_the_device_coupling"]),
    "Vulkan's work groups left at Taichi's 128 threads": (
        "wormfield/runtime.py", "VULKAN_BLOCK_DIM = 1024", "VULKAN_BLOCK_DIM = 128",
        ["tests/gpu/test_vulkan.py::test_a_field_too_large_for_taichis_default_work_groups_runs_and_its_worms_agree"]),
    "the turn's side flipped in the field weights": (
        "wormfield/descending.py", 'side = s["turn"] * np.cos(th)', 'side = -s["turn"] * np.cos(th)',
        ["tests/unit/test_descending.py"]),
    "the squeeze not clipped to [0, 1]": (
        "wormfield/descending.py", "return np.clip(1.0 - abs(amount) * weak, 0.0, 1.0)",
        "return 1.0 - abs(amount) * weak", ["tests/unit/test_descending.py"]),
    "the disc end caps only a quarter turn's chords": (
        "mechanics/geometry.py", 'cap_spans = [n // 4] if p.end_cap_chords == "quarter" else list(range(n // 4, n // 2))',
        "cap_spans = [n // 4]",
        ["tests/physics/test_body.py::test_the_end_rings_keep_their_rest_width_while_crawling"]),
    "the pitch's squeeze left out": (
        "wormfield/descending.py", "np.where(within, ahead, behind) * side_weakening(pitch, d.pitch_squeeze, sectors)[None, :]",
        "np.where(within, ahead, behind)", ["tests/unit/test_descending.py"]),
    "the squeeze behind the reach not grown with the command": (
        "wormfield/descending.py", 'd.turn_squeeze_behind * abs(s["turn"])', "d.turn_squeeze_behind",
        ["tests/unit/test_descending.py"]),
    "the prescribed bias over the whole body whatever its reach": (
        "mechanics/prescribed.py", "np.where(within_reach(rings, reach)[:, None], circ * side[None, :], circ)",
        "circ * side[None, :]",
        ["tests/physics/test_closed_loop.py::test_an_uneven_squeeze_ahead_of_the_first_anchor_turns_the_body_and_behind_it_turns_it_back"]),
    "a set_descending change not rerun where the field ran ahead": (
        "wormfield/simulation.py", "        if self.coupling is not None:\n            self.coupling.rewind()\n", "",
        ["tests/api/test_public_api.py::test_a_signal_changed_mid_run_reruns_what_the_field_ran_ahead"]),
    "MCAP log_time in microseconds": (
        "logs/recorder.py", "ns = int(round(t * 1e9))", "ns = int(round(t * 1e6))", ["tests/cli/test_logs.py"]),
    "the replay's metric times in milliseconds": (
        "logs/replay.py", '''    for t_ns, m in run.messages.get("/metrics", []):
        scene.at(t_ns / 1e9)''', '''    for t_ns, m in run.messages.get("/metrics", []):
        scene.at(t_ns / 1e6)''', ["tests/cli/test_replay_values.py"]),
    "the replay's metric values off": (
        "logs/scene.py", "value = getattr(m, name) * factor", "value = 1.01 * getattr(m, name) * factor",
        ["tests/cli/test_replay_values.py"]),
    "the terrain's heights written transposed": (
        "logs/recorder.py", "msg.heights.extend(np.asarray(ground.heights, np.float32).ravel().tolist())",
        "msg.heights.extend(np.asarray(ground.heights, np.float32).T.ravel().tolist())", ["tests/cli/test_logs.py"]),
    "the live view's records at milliseconds for seconds": (
        "logs/live.py", "        scene.at(obs.t)\n", "        scene.at(obs.t * 1e3)\n", ["tests/cli/test_view.py"]),
    "the readout blur not normalised": (
        "wormfield/coupling.py", "out[k, j] += W[k, i] * g / g.sum()", "out[k, j] += W[k, i] * g",
        ["tests/unit/test_mechanics_units.py"]),
    "the injections into Ia and Ip swapped in the loop": (
        "sensors/feedback.py", "        return self.queue.popleft()", "        return self.queue.popleft()[::-1]",
        ["tests/physics/test_closed_loop_oracle.py"]),
    "the chunks after a corrupt one dropped": (
        "logs/reader.py", "                run.corrupt.append((ci.message_start_time / 1e9, ci.message_end_time / 1e9, "
        "f\"{type(e).__name__}: {e}\"))\n                continue",
        "                run.corrupt.append((ci.message_start_time / 1e9, ci.message_end_time / 1e9, "
        "f\"{type(e).__name__}: {e}\"))\n                break", ["tests/cli/test_logs.py"]),
    "a sweep's failed-worker rows kept on resume": (
        "experiments/sweep.py", 'if r["key"] in planned and not worker_failed(r["error"]) and',
        'if r["key"] in planned and', ["tests/cli/test_resume.py::test_a_row_whose_worker_failed_is_rerun_on_resume"]),
    "a field set by the writer one component per element": (
        "wormfield/device.py", "at += cell * components[k]", "at += cell", ["tests/unit/test_device.py"]),
    "the body reset with its velocities at its positions": (
        "mechanics/body.py", "device.Writer(self.x, self.x_prev, self.v,", "device.Writer(self.x, self.v, self.x_prev,",
        ["tests/unit/test_mechanics_units.py::test_a_reset_puts_the_body_at_rest_where_told"]),
    "a source excerpt cached without its lines": (
        "wormfield/source_excerpts.py", 'node.lineno, node.col_offset, getattr(node, "end_lineno", None),',
        "node.col_offset,",
        ["tests/unit/test_source_excerpts.py"]),
}


def _dirty(path: str) -> bool:
    r = subprocess.run(["git", "diff", "--quiet", "--", path], cwd=ROOT)
    return r.returncode != 0


def run_one(name: str) -> tuple[str, float]:
    """('caught' | 'MISSED' | 'text not found', seconds)."""
    path, old, new, tests = MUTATIONS[name]
    full = os.path.join(ROOT, path)
    with open(full) as fh:
        source = fh.read()
    if source.count(old) != 1:
        return "text not found", 0.0
    t0 = time.perf_counter()
    try:
        with open(full, "w") as fh:
            fh.write(source.replace(old, new))
        r = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests],
                           cwd=ROOT, capture_output=True, text=True)
    finally:
        with open(full, "w") as fh:
            fh.write(source)
    return ("caught" if r.returncode != 0 else "MISSED"), time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", metavar="NAME", help="these mutations only (names as --list prints them)")
    ap.add_argument("--list", action="store_true", help="print the mutations and their tests")
    args = ap.parse_args()
    names = args.only or list(MUTATIONS)
    for n in names:
        if n not in MUTATIONS:
            ap.error(f"{n!r}: not a mutation; --list prints them")
    if args.list:
        for n in names:
            print(f"{n}: {MUTATIONS[n][0]} -> {' '.join(MUTATIONS[n][3])}")
        return 0
    dirty = sorted({MUTATIONS[n][0] for n in names if _dirty(MUTATIONS[n][0])})
    if dirty:
        print(f"uncommitted changes in {', '.join(dirty)}: commit or stash them first", file=sys.stderr)
        return 2
    print("| planted bug | file | result | s |\n|---|---|---|---|", flush=True)
    missed = 0
    for n in names:
        result, seconds = run_one(n)
        missed += result != "caught"
        print(f"| {n} | {MUTATIONS[n][0]} | {result} | {seconds:.0f} |", flush=True)
    return 1 if missed else 0


if __name__ == "__main__":
    raise SystemExit(main())
