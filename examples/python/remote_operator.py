#!/usr/bin/env python3
"""A remote cdpr operator in Python, over Zenoh (pip install eclipse-zenoh==1.10.2).

It declares its liveliness token, acquires control, drives the plate a short way with a
velocity command (renewing the lease as it goes), holds, releases control and prints the
telemetry it saw. Control is bound to this Zenoh session: the reply to `acquire` carries a
`token` that every later command, renew and release must attach (Zenoh attachment, the
token's text); without it the bridge refuses them (reason `not_the_holder_session`).
Run it against `cdpr up --headless` (or `cdpr bridge` on a robot):

    python3 examples/python/remote_operator.py --endpoint tcp/127.0.0.1:7447

Exit status 0 means the plate moved the way it was told; anything else is a failure with a
message, so CI can run this as a test. Key expressions and payloads: docs/remote-api.md and
configs/schemas/.
"""

import argparse
import json
import sys
import threading
import time

import zenoh


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--endpoint", default="tcp/127.0.0.1:7447", help="the bridge's Zenoh endpoint")
    ap.add_argument("--robot", default="creator", help="robot name (keys are cdpr/<robot>/...)")
    ap.add_argument("--operator", default="python", help="operator id")
    ap.add_argument("--speed", type=float, default=0.05, help="plate speed along x, m/s")
    ap.add_argument("--seconds", type=float, default=2.0, help="how long to drive")
    args = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([args.endpoint]))
    base = f"cdpr/{args.robot}"

    with zenoh.open(conf) as session:
        token = session.liveliness().declare_token(f"{base}/operators/{args.operator}")

        # The control token once acquired: attached to commands and control queries.
        control = {"token": None}

        def query(key, payload=None):
            body = json.dumps(payload) if payload is not None else None
            token = control["token"] if key.endswith("/control") else None
            for reply in session.get(key, payload=body, attachment=token, timeout=3.0):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_string())
                raise RuntimeError(f"{key}: error reply {reply.err.payload.to_string()}")
            raise RuntimeError(f"{key}: no reply (is the bridge running at {args.endpoint}?)")

        lock = threading.Lock()
        states = []
        events = []

        def on_state(sample):
            with lock:
                states.append(json.loads(sample.payload.to_string()))

        def on_event(sample):
            with lock:
                events.append(json.loads(sample.payload.to_string()))

        session.declare_subscriber(f"{base}/state", on_state)
        session.declare_subscriber(f"{base}/events", on_event)

        # Wait for telemetry, so the start position is known.
        deadline = time.time() + 10.0
        while time.time() < deadline:
            with lock:
                if states:
                    break
            time.sleep(0.05)
        else:
            print("no telemetry on", f"{base}/state", file=sys.stderr)
            return 1
        status = query(f"{base}/status")
        print("status:", json.dumps(status))
        if status.get("safety_state") in ("estop_latched", "fault"):
            print("robot is e-stopped or faulted; reset it first", file=sys.stderr)
            return 1

        lease = 1.0
        reply = query(f"{base}/control", {"operator": args.operator, "action": "acquire", "lease_s": lease})
        print("control:", json.dumps({k: v for k, v in reply.items() if k != "token"}))  # the token is a secret
        if not reply["granted"]:
            print("control refused:", reply.get("reason"), file=sys.stderr)
            return 1
        control["token"] = reply["token"]

        def put(key, payload):
            session.put(key, json.dumps(payload), attachment=control["token"])

        with lock:
            start = states[-1]["commanded_position"]

        velocity = {"operator": args.operator, "plate_linear_velocity": [args.speed, 0.0, 0.0]}
        t0 = last_renew = time.time()
        while time.time() - t0 < args.seconds:
            # The command is also the heartbeat: the core stops after 200 ms without one.
            put(f"{base}/cmd/velocity", velocity)
            if time.time() - last_renew > lease / 3:
                r = query(f"{base}/control", {"operator": args.operator, "action": "renew", "lease_s": lease})
                if not r["granted"]:
                    print("lost control:", r.get("reason"), file=sys.stderr)
                    return 1
                last_renew = time.time()
            time.sleep(0.05)
        put(f"{base}/cmd/hold", {"operator": args.operator})
        time.sleep(0.5)
        print("release:", json.dumps(query(f"{base}/control", {"operator": args.operator, "action": "release"})))

        with lock:
            end = states[-1]["commanded_position"]
            n = len(states)
            rejected = [e for e in events if e.get("kind") == "command_rejected"]
        moved = end[0] - start[0]
        print(f"telemetry samples: {n}; plate commanded x moved {moved:+.3f} m "
              f"(from {start[0]:.3f} to {end[0]:.3f}); rejections: {len(rejected)}")
        for e in rejected:
            print("  rejected:", json.dumps(e))
        token.undeclare()
        # Expect at least a third of the distance asked for (shaping ramps speed up and down).
        if moved < args.speed * args.seconds / 3:
            print("the plate did not move as commanded", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
