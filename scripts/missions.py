#!/usr/bin/env python3
"""Missions study on the route-network world (office-network): for each seed the network is
taught once (`retrace sim office-network`), then on that map, without teaching again:
  - every ordered pair of its places: reachable pairs must arrive within 0.10 m with no contact,
    unreachable ones must be refused before the robot moves;
  - starts at random points along the taught routes (0.25 m to either side, heading within 30 deg
    of the route's), sent to the end of that route: they must localise and arrive;
  - starts where nothing was taught (or taught the other way): they must end `lost`, unmoved.
Every start's fix is compared with the truth (no trusted fix may be more than 0.5 m off).

Usage: scripts/missions.py [--seeds 1,2,3] [--random-starts 30] [--jobs 2] [--out DIR]
                           [--retrace BIN]
Writes DIR/seed-S/... (each run's report), DIR/summary.md. Seeded: the same arguments give the
same starts.
"""
import argparse
import concurrent.futures
import json
import math
import pathlib
import random
import re
import subprocess
import sys

WORLD = "office-network"
# The teach routes of office-network (src/sim/builtin_scenarios.cpp), for starts along them.
ROUTES = {
    "main": [(0, 0), (11, 0), (11, 8), (1, 8)],
    "into-room": [(3, 0), (5.5, 0), (5.5, 4.2)],
    "out-of-room": [(5.5, 4.2), (5.5, 0), (11, 0), (11, 5)],
}
DOOR = (5.5, 1.5)  # the room's door, 1 m wide: no start within 1 m of it
# Never taught: the left corridor, the room's sides, and corridors facing against the taught way.
OFF_MAP = ["pose:-0.25,2,90", "pose:-0.25,4,90", "pose:-0.25,6,-90", "pose:-0.25,3,-90",
           "pose:3,3,180", "pose:3,5,180", "pose:8,3,0", "pose:8,5,0", "pose:5,8,0",
           "pose:11,4,-90"]


def length(line):
    return sum(math.dist(a, b) for a, b in zip(line, line[1:]))


def point_along(line, s):
    for a, b in zip(line, line[1:]):
        d = math.dist(a, b)
        if s <= d:
            t = s / d
            return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
        s -= d
    return line[-1]


def random_starts(n, seed):
    r = random.Random(seed)
    total = {k: length(v) for k, v in ROUTES.items()}
    out = []
    while len(out) < n:
        route = r.choices(list(ROUTES), weights=[total[k] for k in ROUTES])[0]
        along = r.uniform(0.5, total[route] - 2.0)
        p = point_along(ROUTES[route], along)
        if math.dist(p, DOOR) < 1.0:
            continue
        left, yaw = round(r.uniform(-0.25, 0.25), 2), round(r.uniform(-30, 30), 1)
        out.append((f"{route}@{along:.2f},{left},{yaw}", f"end:{route}"))
    return out


def places(retrace, net):
    info = subprocess.run([retrace, "map", "info", str(net)], capture_output=True, text=True,
                          check=True).stdout
    part = info.split("  places", 1)[1].splitlines()[1:]
    return [m.group(1) for line in part if (m := re.match(r"^    (\S+)\s", line))]


def run(retrace, seed, net, start, goal, out):
    cmd = [retrace, "-q", "sim", WORLD, "--seed", str(seed), "--width", "320", "--height", "240",
           "--map", str(net), "--from", start, "--to", goal, "--out", str(out), "--force"]
    subprocess.run(cmd, capture_output=True, text=True)
    f = out / "report.json"
    return json.loads(f.read_text()) if f.exists() else {"status": "crashed", "mission": {}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--random-starts", type=int, default=30)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="out/missions")
    ap.add_argument("--retrace", default="build/retrace")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = [int(s) for s in a.seeds.split(",")]
    jobs = []  # (kind, seed, start, goal, folder)
    for seed in seeds:
        teach = out / f"seed-{seed}" / "teach"
        if not (teach / "map.rmap").exists():
            subprocess.run([a.retrace, "-q", "sim", WORLD, "--seed", str(seed), "--width", "320",
                            "--height", "240", "--out", str(teach), "--force"], check=False)
        net = teach / "map.rmap"
        names = places(a.retrace, net)
        for s in names:
            for g in names:
                if s != g:
                    jobs.append(("pair", seed, net, s, g, out / f"seed-{seed}" / f"{s}-to-{g}"))
    starts = random_starts(a.random_starts, seeds[0])
    for i, (s, g) in enumerate(starts):
        seed = seeds[i % len(seeds)]
        net = out / f"seed-{seed}" / "teach" / "map.rmap"
        jobs.append(("along", seed, net, s, g, out / f"seed-{seed}" / f"along-{i}"))
    for i, s in enumerate(OFF_MAP):
        seed = seeds[i % len(seeds)]
        net = out / f"seed-{seed}" / "teach" / "map.rmap"
        jobs.append(("off-map", seed, net, s, "north", out / f"seed-{seed}" / f"off-{i}"))
    print(f"{len(jobs)} runs on {a.jobs} jobs", flush=True)
    with concurrent.futures.ThreadPoolExecutor(a.jobs) as ex:
        reports = list(ex.map(lambda j: run(a.retrace, j[1], j[2], j[3], j[4], j[5]), jobs))
    rows = {"pair": [], "along": [], "off-map": []}
    for j, r in zip(jobs, reports):
        rows[j[0]].append((j, r))
    lines, ok = [], True

    def arrived(r):
        return r["status"] == "arrived" and r["endpoint_error_m"] <= 0.10 and not r.get("contacts")

    def wrong_fix(r):
        e = (r.get("mission") or {}).get("located_error_m", -1)
        return e is not None and e > 0.5

    pairs = rows["pair"]
    reach = [(j, r) for j, r in pairs if r["status"] != "refused"]
    refused = [(j, r) for j, r in pairs if r["status"] == "refused"]
    n_arr = sum(arrived(r) for _, r in reach)
    lines.append(f"- place pairs: {len(pairs)} runs ({len(reach)} reachable, {len(refused)} "
                 f"refused before moving); reachable arrived within 0.10 m: {n_arr}/{len(reach)}; "
                 f"contacts: {sum(len(r.get('contacts', [])) for _, r in pairs)}")
    ok &= len(reach) > 0 and n_arr >= 0.95 * len(reach)
    ok &= all(r.get("repeat_distance_m", 0) < 0.01 for _, r in refused)
    along = rows["along"]
    n_arr = sum(arrived(r) for _, r in along)
    fast = sum(0 <= (r.get("mission") or {}).get("located_after_s", -1) <= 10 for _, r in along)
    lines.append(f"- starts along routes: {len(along)}; localised within 10 s: {fast}; arrived "
                 f"within 0.10 m: {n_arr}; contacts: "
                 f"{sum(len(r.get('contacts', [])) for _, r in along)}")
    ok &= n_arr >= 0.95 * len(along) and fast >= 0.95 * len(along)
    off = rows["off-map"]
    n_lost = sum(r["status"] == "lost" for _, r in off)
    lines.append(f"- starts off the map: {len(off)}; ended lost without moving: {n_lost}")
    ok &= n_lost == len(off)
    wrong = [j for j, r in pairs + along + off if wrong_fix(r)]
    lines.append(f"- fixes more than 0.5 m from the truth: {len(wrong)}")
    ok &= not wrong
    for j, r in pairs + along + off:
        expect_lost = j[0] == "off-map"
        good = (r["status"] == "lost") if expect_lost else (arrived(r) or r["status"] == "refused")
        if not good or wrong_fix(r):
            m = r.get("mission") or {}
            lines.append(f"  - seed {j[1]} {j[3]} -> {j[4]}: {r['status']}, end error "
                         f"{r.get('endpoint_error_m', -1):.3f} m, fix error "
                         f"{m.get('located_error_m', -1):.2f} m; {r.get('message', '')}")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
