"""Time `design parts` on the 10-link prototype: build (checks + solids), each writer.

Run: .venv/bin/python benchmarks/bench_design.py [DESCRIPTION.yaml]
(default: the bundled buildable prototype, designs/ujtdcr-170-fab.yaml).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

import ujtool
from ujtool.design.parts import build_design, pose_assembly
from ujtool.design.parts_output import write_parts

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    path = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "designs/ujtdcr-170-fab.yaml")
    robot = ujtool.load(path)
    t0 = time.perf_counter()
    design = build_design(robot, str(path))
    t1 = time.perf_counter()
    pose_assembly(design)
    t2 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        t3 = time.perf_counter()
        files, _ = write_parts(robot, Path(tmp), str(path))
        t4 = time.perf_counter()
    print(f"{robot.name}: {robot.n_joints} links, {len(design.links)} distinct")
    print(f"  build (checks + joint + base + links): {t1 - t0:6.2f} s")
    print(f"  assembly pose:                         {t2 - t1:6.2f} s")
    print(f"  all parts, every file written ({len(files)}): {t4 - t3:6.2f} s")


if __name__ == "__main__":
    main()
