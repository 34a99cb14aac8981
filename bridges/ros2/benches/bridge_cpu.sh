#!/usr/bin/env bash
# The bridge's CPU at the default rates: `cdpr up --headless [--ros2]`, one Zenoh subscriber
# on `**` (every key the bridge puts, JSON and ROS 2), the bridge process's utime + stime
# over 10 s from /proc/<pid>/stat. Needs python3 with eclipse-zenoh.
# Usage: bridges/ros2/benches/bridge_cpu.sh CDPR_BIN PORT [--ros2]
set -euo pipefail
BIN=$1; PORT=$2; shift 2
LOGS=$(mktemp -d)
"$BIN" up --headless -l "tcp/127.0.0.1:$PORT" "$@" --iceoryx-prefix "cpu${PORT}_" --log-dir "$LOGS" > "$LOGS/up.log" 2>&1 &
UP=$!
trap 'kill -INT $UP 2>/dev/null; wait $UP 2>/dev/null || true' EXIT
sleep 10
BR=$(pgrep -f "cdpr bridge.*$PORT" | head -1)
python3 - "$PORT" <<'PY' &
import json, os, sys, time, zenoh
c = zenoh.Config()
c.insert_json5("mode", '"peer"')
c.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{sys.argv[1]}"]))
c.insert_json5("scouting/multicast/enabled", "false")
s = zenoh.open(c)
n = [0]
sub = s.declare_subscriber("**", lambda x: n.__setitem__(0, n[0] + 1))
time.sleep(14)
print("samples/s to the subscriber: %.0f" % (n[0] / 14), flush=True)
os._exit(0)  # Zenoh's threads would keep a finished script alive
PY
SUB=$!
sleep 2
ticks() { sed 's/.*) //' "/proc/$BR/stat" | awk '{print $12 + $13}'; }
T1=$(ticks); S1=$(date +%s.%N)
sleep 10
T2=$(ticks); S2=$(date +%s.%N)
python3 -c "print('bridge CPU %.1f %% of one core' % (100 * ($T2 - $T1) / $(getconf CLK_TCK) / ($S2 - $S1)))"
wait $SUB
