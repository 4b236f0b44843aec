#!/usr/bin/env python3
"""The peak tilt in the 0.2 s hold after the wipe's path (docs/results.md §6): outside the
moving phase the verdict measures, so it is reported beside the verdicts, not judged.

Runs one `tactus bench policies --cell … --window 0,20` per law × board × speed (seed 0, every
tick kept), then reads each cell's trace: the hold is every tick after the last one at which
the path reference moved. Only completed runs are summarised (a stopped run's "hold" is its
braking).

    python3 tools/hold_tilt.py [--tactus target/release/tactus] [--out DIR]
"""
import argparse, json, os, subprocess, sys

LAWS = [
    "case1", "computed_torque", "law_task_frozen_ff_coupled_vt_int",
    "law_task_tracked_ff_coupled_vt_pi", "law_joint_frozen_ff_coupled_vt_int",
    "law_task_frozen_noff_coupled_vt_int", "law_task_tracked_noff_coupled_vt_int",
    "joint_hybrid", "law_joint_tracked_noff_coupled_vt_int",
    "law_task_frozen_noff_coupled_vt_pi", "law_task_tracked_noff_coupled_vt_pi",
    "law_joint_frozen_noff_coupled_vt_pi", "law_joint_tracked_noff_coupled_vt_pi",
]
BOARDS = ["exact", "tilt1off2"]
SPEEDS = ["0.10", "0.20", "1.00"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tactus", default="target/release/tactus")
    ap.add_argument("--out", default="hold-tilt")
    a = ap.parse_args()
    print("law  board  speed  verdict  peak tilt moving °  peak tilt in the hold °")
    for law in LAWS:
        for board in BOARDS:
            for v in SPEEDS:
                cell = f"whiteboard-{law}-{v}-{board}-damped-fixed-default"
                cmd = [a.tactus, "bench", "policies", "--speeds", v, "--mismatch", board,
                       "--loops", "damped", "--seeds", "1", "--policies", law,
                       "--cell", cell, "--window", "0,20", "--out", a.out]
                run = subprocess.run(cmd, capture_output=True, text=True)
                if run.returncode != 0:
                    sys.exit(f"{' '.join(cmd)}\n{run.stderr}")
                base = os.path.join(a.out, "cells", cell)
                with open(base + ".json") as f:
                    result = json.load(f)
                with open(base + ".trace") as f:
                    trace = json.load(f)
                if result["stop"]:
                    # A stop after the path (the hold) leaves the moving phase's peak below the limit.
                    moving = result["peak_tilt_deg"]
                    peak = "—" if moving is None else f"{moving:.2f}"
                    print(f"{law}  {board}  {v}  stopped ({result['stop']})  {peak}")
                    continue
                end = max(s["t"] for s in trace if s["ref_speed"] > 1e-9)
                hold = [s["tilt_deg"] for s in trace if s["t"] > end]
                print(f"{law}  {board}  {v}  {result['amended']}  "
                      f"{result['peak_tilt_deg']:.2f}  {max(hold):.2f}")


if __name__ == "__main__":
    main()
