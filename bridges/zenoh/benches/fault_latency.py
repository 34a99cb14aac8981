#!/usr/bin/env python3
"""Fault-to-stop latencies of the bridge, measured over Zenoh (pip install eclipse-zenoh==1.10.2).

Starts `cdpr sim`, `cdpr core` and `cdpr bridge` (on their own iceoryx2 prefix and a loopback
port), then for each fault measures, from the fault (the signal sent, or the last renew), the
time until the bridge announces it on `events` and until `state` shows the robot no longer
following the operator (safety state not `ok`, or mode `hold`):

- operator SIGKILL (`cdpr teleop` streaming velocity): its liveliness token goes;
- operator SIGSTOP (`cdpr teleop --lease L`): the command watchdog, then the lease lapse;
- lease lapse (this script streams velocity and never renews a 1 s lease);
- core SIGKILL: the bridge's core timeout (`core_lost`).

Times include Zenoh on loopback and the 100 Hz decimation of `state` (10 ms resolution).
Run from the repository root after `cargo build -p cdpr --bin cdpr`:

    python3 bridges/zenoh/benches/fault_latency.py [--cdpr target/debug/cdpr] [--runs 5]

It prints one line per run and a summary (median / max) per fault.
"""

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import zenoh

ROBOT = "lifting-loops"
BASE = f"cdpr/{ROBOT}"


class Watch:
    """Telemetry and events with their arrival times (time.monotonic)."""

    def __init__(self, session):
        self.lock = threading.Lock()
        self.states = []
        self.events = []
        session.declare_subscriber(f"{BASE}/state", self._on(self.states))
        session.declare_subscriber(f"{BASE}/events", self._on(self.events))

    def _on(self, into):
        def cb(sample):
            v = json.loads(sample.payload.to_string())
            with self.lock:
                into.append((time.monotonic(), v))

        return cb

    def first(self, which, after, pred, timeout=30.0):
        """Arrival time of the first message at or after `after` satisfying `pred`."""
        if after is None:
            return None
        end = time.monotonic() + timeout
        while True:
            with self.lock:
                for t, v in getattr(self, which):
                    if t >= after and pred(v):
                        return t
            if time.monotonic() >= end:
                return None
            time.sleep(0.002)

    def stopped_after(self, after):
        return self.first(
            "states", after, lambda s: s["safety_state"] != "ok" or s["mode"] == "hold"
        )


def spawn(cdpr, args, log_dir, name):
    log = open(os.path.join(log_dir, f"{name}.log"), "w")
    return subprocess.Popen([cdpr, *args], stdout=log, stderr=log, stdin=subprocess.DEVNULL)


def query(session, key, payload=None, attachment=None):
    body = json.dumps(payload) if payload is not None else None
    for r in session.get(key, payload=body, attachment=attachment, timeout=3.0):
        if r.ok is not None:
            return json.loads(r.ok.payload.to_string())
    raise RuntimeError(f"{key}: no reply")


def wait(pred, timeout=60.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        v = pred()
        if v:
            return v
        time.sleep(0.02)
    raise RuntimeError("timed out")


def ms(a, b):
    return None if a is None or b is None else round((b - a) * 1e3, 1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cdpr", default="target/debug/cdpr")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--port", type=int, default=18190)
    args = ap.parse_args()
    ep = f"tcp/127.0.0.1:{args.port}"
    log_dir = tempfile.mkdtemp(prefix="cdpr-fault-latency-")
    common = ["--config", "configs/lifting-loops.toml", "--iceoryx-prefix", f"fl{os.getpid()}_"]
    home = ["--home", "2,1.75,1.6"]
    sim = spawn(args.cdpr, ["sim", *common, *home], log_dir, "sim")
    core = spawn(args.cdpr, ["core", *common, *home], log_dir, "core")
    bridge = spawn(args.cdpr, ["bridge", *common, "-l", ep], log_dir, "bridge")
    procs = [sim, core, bridge]
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([ep]))
    results = {}

    def note(fault, announced, stopped):
        results.setdefault(fault, []).append((announced, stopped))
        print(f"{fault:<28} announced {announced} ms, stop seen {stopped} ms", flush=True)

    try:
        session = wait(lambda: _open(conf))
        w = Watch(session)
        wait(lambda: w.states)

        def teleop(op, lease="2"):
            a = ["teleop", "-e", ep, "--robot", ROBOT, "--operator", op, "--lease", lease,
                 "velocity", "--linear", "0.02,0,0", "--for", "60"]
            p = spawn(args.cdpr, a, log_dir, op)
            procs.append(p)
            wait(lambda: query(session, f"{BASE}/status").get("holder") == op)
            t = time.monotonic()
            wait(lambda: w.first("states", t, lambda s: s["mode"] == "velocity", 0.1))
            return p

        for run in range(args.runs):
            p = teleop(f"k{run}")
            t = time.monotonic()
            p.send_signal(signal.SIGKILL)
            p.wait()
            ev = w.first("events", t, lambda e: "vanished" in (e.get("message") or ""))
            note("operator SIGKILL", ms(t, ev), ms(t, w.stopped_after(t)))

            p = teleop(f"s{run}", lease="1")
            t = time.monotonic()
            p.send_signal(signal.SIGSTOP)
            ev = w.first("events", t, lambda e: "lease not renewed" in (e.get("message") or ""))
            note("operator SIGSTOP (lease 1 s)", ms(t, ev), ms(t, w.stopped_after(t)))
            p.send_signal(signal.SIGKILL)
            p.wait()

            op = f"l{run}"
            token = session.liveliness().declare_token(f"{BASE}/operators/{op}")
            r = wait(lambda: _granted(session, op))
            t = time.monotonic()
            vel = json.dumps({"operator": op, "plate_linear_velocity": [0.02, 0, 0]})
            ev = None
            while ev is None and time.monotonic() - t < 10:
                session.put(f"{BASE}/cmd/velocity", vel, attachment=r["token"])
                time.sleep(0.02)
                ev = w.first("events", t, lambda e: "lease not renewed" in (e.get("message") or ""), 0)
            following = w.first(
                "states", t, lambda s: s["mode"] == "velocity" and s["safety_state"] == "ok", 0
            )
            stop = w.first(
                "states", following, lambda s: s["safety_state"] != "ok" or s["mode"] == "hold", 0
            )
            note("lease lapse (1 s, from grant)", ms(t, ev), ms(t, stop))
            token.undeclare()

        for run in range(args.runs):
            t = time.monotonic()
            core.send_signal(signal.SIGKILL)
            core.wait()
            ev = w.first("events", t, lambda e: e.get("kind") == "core_lost")
            note("core SIGKILL", ms(t, ev), None)
            core = spawn(args.cdpr, ["core", *common, *home], log_dir, f"core{run}")
            procs.append(core)
            t = time.monotonic()
            w.first("events", t, lambda e: e.get("kind") == "core_back", 60)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
    print("\nsummary (ms from the fault): announced median / max; stop seen median / max")
    for fault, rows in results.items():
        a = [x for x, _ in rows if x is not None]
        s = [y for _, y in rows if y is not None]
        fmt = lambda v: f"{statistics.median(v):.1f} / {max(v):.1f}" if v else "-"
        print(f"  {fault:<28} {fmt(a):>16}   {fmt(s):>16}   ({len(rows)} runs)")
    print(f"logs: {log_dir}")
    return 0


def _open(conf):
    try:
        return zenoh.open(conf)
    except Exception:
        return None


def _granted(session, op):
    r = query(session, f"{BASE}/control", {"operator": op, "action": "acquire", "lease_s": 1.0})
    return r if r.get("granted") else None


if __name__ == "__main__":
    sys.exit(main())
