#!/usr/bin/env python3
"""Blind movers study: generated corridor worlds (2.4-3.4 m wide) with one mover that never
yields (a cart pushed without looking, 0.3-0.8 m/s), head-on, overtaken (slower, ahead, going the
same way; it turns back at the far end), crossing (from wall to wall and back, standing 12-25 s at
each wall, as a cart taken from room to room) and shuttle (the same with 1-4 s stands: a lane no
robot can cross safely, since the cart is back before the robot is through; the verdict asked is
0 contacts and a stop, `blocked`); each world taught and repeated once in closed loop with
`retrace bench`; then per kind: arrivals, contacts, how runs ended. Kind office: the built-in
office with such a cart coming down its second or third corridor at the robot, setting off at a
random moment. Kind diagonal: a cart crossing the corridor at a slant (25-60 deg to it, from
one wall to the other ahead of the robot and back, standing 8-20 s at each), as from door to
door. Kind narrow: head-on in a 1.9-2.3 m corridor, little room aside. Kind behind: a cart
faster than the robot (0.45-0.7 m/s) coming from behind it down the middle, which a forward
180 deg laser never sees (the repeat starts 1.5 m along the route). Kind wide: head-on in a
2.8-3.4 m corridor with a cart 0.9-1.2 m wide (a bed or a pallet truck), wider than a person;
wide-slow the same at 0.1-0.2 m/s, slower than the tracker's usual threshold.

Usage: scripts/blind_movers.py [--per-kind N] [--first-seed S] [--jobs J] [--out DIR] [--retrace BIN]
Writes DIR/worlds/*.yaml, DIR/bench/ (bench's results), DIR/summary.md. Seeded: the same
arguments give the same worlds.
"""
import argparse
import json
import math
import pathlib
import random
import subprocess
import sys

KINDS = ("head-on", "overtaken", "crossing", "shuttle", "office", "diagonal", "narrow", "behind",
         "wide", "wide-slow")


def office_world(seed, r):
    """The built-in office (3 m corridors round an inner room, a 29 m route with two left turns)
    with a cart pushed blind down the middle of its second or third corridor towards the robot,
    setting off at a random moment as the robot comes (office-cart is one such world)."""
    speed = round(r.uniform(0.3, 0.8), 2)
    cart = [round(r.uniform(0.5, 0.8), 2), round(r.uniform(0.45, 0.6), 2), 1.0]
    off = round(r.uniform(-0.2, 0.2), 2)
    pause = 90
    if r.random() < 0.5:
        start, a, b = round(r.uniform(25, 55), 1), [11 + off, 8.3], [11 + off, 0.8]
    else:
        start, a, b = round(r.uniform(55, 80), 1), [1.5, 8 + off], [10.5, 8 + off]
    leg = ((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5 / speed
    # It stands at `from` from the repeat's start and sets off at `start` s (start < pause).
    phase = round(2 * (leg + pause) - start, 2)
    mover = {"name": "cart", "size": cart, "from": a, "to": b, "speed": speed, "pause_s": pause,
             "phase_s": phase, "attentive": False}
    name = f"blind-office-{seed}"
    text = f"""extends: office
name: {name}
description: Generated (office), a blind cart at {speed} m/s setting off at {start} s.
repeat:
  movers:
    - {json.dumps(mover)}
"""
    return name, text


def world(kind, seed):
    r = random.Random(seed * 1000 + KINDS.index(kind))
    if kind == "office":
        return office_world(seed, r)
    width = round(r.uniform(2.4, 3.4), 2)
    length = round(r.uniform(12, 16), 1)
    speed = round(r.uniform(0.3, 0.8), 2)
    cart = [round(r.uniform(0.5, 0.8), 2), round(r.uniform(0.45, 0.6), 2), 1.0]
    off = round(r.uniform(-0.15, 0.15), 2)  # about the middle, as a cart pushed down a corridor
    if kind == "narrow":  # head-on where the room aside is tight
        width = round(r.uniform(1.9, 2.3), 2)
        cart[0] = round(r.uniform(0.5, 0.65), 2)
    if kind in ("wide", "wide-slow"):  # a bed or a pallet truck: a face wider than a person's
        width = round(r.uniform(2.8, 3.4), 2)
        cart[1] = round(r.uniform(0.9, 1.2), 2)
        if kind == "wide-slow":
            speed = round(r.uniform(0.1, 0.2), 2)
    if kind in ("head-on", "narrow", "wide", "wide-slow"):
        mover = {"from": [length - 1.0, off], "to": [0.3, off], "pause_s": 60}
    elif kind == "behind":  # faster than the robot, from behind it, the same way
        speed = round(r.uniform(0.45, 0.7), 2)
        # It stands behind the robot's start (the repeat starts 1.5 m along the route), sets off
        # `start` s into the repeat, passes the robot, stands 3 s at the far end and comes back
        # at it (it would block the route's end if it stayed). Its cycle: out, 3 s, back, 3 s.
        start, a, b = r.uniform(0.5, 3), [-0.3, off], [length - 0.5, off]
        leg = (b[0] - a[0]) / speed
        mover = {"from": a, "to": b, "pause_s": 3, "phase_s": round(2 * leg + 6 - start, 2)}
    elif kind == "diagonal":  # across the corridor at 25-60 deg to it, as from door to door
        half = width / 2 - cart[1] / 2 - 0.1
        x = round(r.uniform(4, length - 6), 1)
        run = round(2 * half / math.tan(math.radians(r.uniform(25, 60))), 1)
        mover = {"from": [x, -half] if r.random() < 0.5 else [x, half],
                 "pause_s": round(r.uniform(8, 20), 1), "phase_s": round(r.uniform(0, 6), 1)}
        mover["to"] = [x + run, -mover["from"][1]]
    elif kind == "overtaken":
        speed = round(r.uniform(0.12, 0.25), 2)  # slower than the robot: it catches up
        mover = {"from": [2.5, off], "to": [length - 0.8, off], "pause_s": 3}
    else:
        x = round(r.uniform(4, length - 4), 1)
        half = width / 2 - cart[1] / 2 - 0.1
        pause = round(r.uniform(1, 4) if kind == "shuttle" else r.uniform(12, 25), 1)
        mover = {"from": [x, -half], "to": [x, half], "pause_s": pause,
                 "phase_s": round(r.uniform(0, 6), 1)}
    mover.update({"name": "cart", "size": cart, "speed": speed, "attentive": False})
    name = f"blind-{kind}-{seed}"
    text = f"""name: {name}
description: Generated ({kind}), {width} m corridor, a blind cart at {speed} m/s.
seed: {seed}
corridor:
  start: [0, 0, 0]
  width: {width}
  style: office
  segments:
    - {{straight: {length}}}
  door_every: 4
  poster_every: 2.5
  poster_variants: 6
  light_every: 3
teach:
  speed: 0.3
repeat:
  start_offset: [{1.5 if kind == "behind" else 0.0}, {round(r.uniform(-0.1, 0.1), 2)}, {round(r.uniform(-3, 3), 1)}]
  movers:
    - {json.dumps(mover)}
"""
    return name, text


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--per-kind", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="out/blind-movers")
    ap.add_argument("--retrace", default="build/retrace")
    # behind only when asked: with the simulator's forward 180 deg laser no robot sees it come
    # (`--config` with `sim: {laser_fov_deg: 360}` gives it a laser all round).
    ap.add_argument("--kinds", default=",".join(k for k in KINDS if k != "behind"))
    ap.add_argument("--config", help="YAML given to every run (retrace bench --config)")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    (out / "worlds").mkdir(parents=True, exist_ok=True)
    files = []
    for kind in a.kinds.split(","):
        for seed in range(a.first_seed, a.first_seed + a.per_kind):
            name, text = world(kind, seed)
            f = out / "worlds" / f"{name}.yaml"
            f.write_text(text)
            files.append(str(f))
    cmd = [a.retrace, "-q", "bench", "--scenarios", *files, "--methods", "ours", "--seeds", "1",
           "--jobs", str(a.jobs), "--width", "320", "--height", "240", "--out", str(out / "bench"),
           "--force"] + (["--config", a.config] if a.config else [])
    print(" ".join(cmd[:4]), f"... {len(files)} worlds", flush=True)
    subprocess.run(cmd, check=False)
    by_world = {}  # bench keeps a run's report in more than one place: one row per world
    for f in sorted((out / "bench").rglob("report.json")):
        r = json.loads(f.read_text())
        by_world[r["scenario"]] = r
    rows = [by_world[k] for k in sorted(by_world)]
    lines = ["| kind | worlds | arrived within 0.10 m | contacts | ended |", "| --- | --- | --- | --- | --- |"]
    ok = True
    for kind in a.kinds.split(","):
        rs = [r for r in rows if r["scenario"].startswith(f"blind-{kind}-")]
        arrived = sum(1 for r in rs if r["status"] == "arrived" and r["endpoint_error_m"] <= 0.10)
        contacts = sum(len(r.get("contacts", [])) for r in rs)
        ended = {}
        for r in rs:
            ended[r["status"]] = ended.get(r["status"], 0) + 1
        lines.append(f"| {kind} | {len(rs)} | {arrived} | {contacts} | "
                     + ", ".join(f"{k} {v}" for k, v in sorted(ended.items())) + " |")
        if kind == "shuttle":  # no safe crossing: a stop, never a contact
            ok &= contacts == 0 and all(r["status"] in ("arrived", "blocked") for r in rs)
        else:
            ok &= contacts == 0 and arrived >= 0.9 * len(rs) and len(rs) > 0
    for r in rows:
        if r.get("contacts") or r["status"] != "arrived":
            lines.append(f"- {r['scenario']}: {r['status']}, {len(r.get('contacts', []))} contacts, "
                         f"end error {r['endpoint_error_m']:.3f} m")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
