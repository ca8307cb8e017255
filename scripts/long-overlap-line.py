#!/usr/bin/env python3
"""Writes a long line with overlap spans for pcsim, cut into sections at its overlaps.

Usage: scripts/long-overlap-line.py SPANS DIR

SPANS spans of 8.5 m, an overlap span every 30 spans (at supports 30, 60, ...; none whose
span would be the line's last), busbar joints every 12 m outside the overlap spans, and
`section_ends_m` at each overlap's first support. Writes DIR/long-SPANS.toml with its two CSV
files and DIR/long-SPANS-scenario.toml (the default pantograph at 160 km/h from 17 m, the
statistics from support 40 to 8 supports before the end). 236 spans is a line of 2.006 km,
2353 spans one of 20.0005 km (docs/lines.md, "Overlaps on a line cut into sections").
"""
import os
import sys

SPAN = 8.5
EVERY = 30
JOINTS = 12.0


def main():
    if len(sys.argv) != 3 or not sys.argv[1].isdigit() or int(sys.argv[1]) < 2 * EVERY:
        sys.exit(f"usage: {sys.argv[0]} SPANS DIR (SPANS a whole number, at least {2 * EVERY})")
    spans, out = int(sys.argv[1]), sys.argv[2]
    os.makedirs(out, exist_ok=True)
    name = f"long-{spans}"
    overlaps = [k for k in range(EVERY, spans - 1, EVERY)]
    inside = [(k * SPAN, (k + 1) * SPAN) for k in overlaps]
    joints, x = [], JOINTS
    while x < spans * SPAN - 1e-9:
        if not any(a - 1e-9 <= x <= b + 1e-9 for a, b in inside):
            joints.append(x)
        x += JOINTS
    with open(os.path.join(out, f"{name}-supports.csv"), "w") as f:
        f.write("x_m\n" + "".join(f"{k * SPAN}\n" for k in range(spans + 1)))
    with open(os.path.join(out, f"{name}-joints.csv"), "w") as f:
        f.write("x_m\n" + "".join(f"{v}\n" for v in joints))
    with open(os.path.join(out, f"{name}.toml"), "w") as f:
        f.write("format = 1\n")
        f.write("section_ends_m = [" + ", ".join(str(k * SPAN) for k in overlaps) + "]\n")
        f.write(f'supports_csv = "{name}-supports.csv"\njoints_csv = "{name}-joints.csv"\n')
        for k in overlaps:
            f.write(f"\n[[overlaps]]\nstart_m = {k * SPAN}\n")
    with open(os.path.join(out, f"{name}-scenario.toml"), "w") as f:
        f.write(f'[catenary]\nline_file = "{name}.toml"\n\n[train]\nspeed_kmh = 160.0\n')
        f.write("start_m = 17.0\n\n[stats]\nskip_start_spans = 40\nskip_end_spans = 8\n")
    print(f"{out}/{name}-scenario.toml: {spans} spans, {len(overlaps)} overlap spans, "
          f"{len(overlaps) + 1} rails, {spans * SPAN} m")


if __name__ == "__main__":
    main()
