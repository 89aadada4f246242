"""Time `design parts` on the 10-link prototype: build (checks + solids), each writer.

Run: .venv/bin/python benchmarks/bench_design.py [DESCRIPTION.yaml]
(default: designs/ujtdcr-170.yaml with joint.half_gap 5.25 and its tendons moved into the
joint modules' open centre, tests/design_support.py: the bundled file routes them inside
the tube wall, where no module can pass them; see docs/readme/design-parts.md).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import ujtool
from ujtool.design.parts import build_design, pose_assembly
from ujtool.design.report import write_parts

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    if len(sys.argv) > 1:
        path = sys.argv[1]
        robot = ujtool.load(path)
    else:
        sys.path.insert(0, str(ROOT / "tests"))
        from design_support import bore_routed

        path, robot = "bore-routed ujtdcr-170", bore_routed()
    t0 = time.perf_counter()
    design = build_design(robot, str(path))
    t1 = time.perf_counter()
    pose_assembly(design)
    t2 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        t3 = time.perf_counter()
        files = write_parts(robot, Path(tmp), str(path))
        t4 = time.perf_counter()
    print(f"{robot.name}: {robot.n_joints} links, {len(design.links)} distinct")
    print(f"  build (checks + joint + base + links): {t1 - t0:6.2f} s")
    print(f"  assembly pose:                         {t2 - t1:6.2f} s")
    print(f"  all parts, every file written ({len(files)}): {t4 - t3:6.2f} s")


if __name__ == "__main__":
    main()
