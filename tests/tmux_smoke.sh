#!/usr/bin/env bash
# Smoke test of the terminal UI in a real terminal: start `cdpr up` in a detached tmux
# session, wait until the panels show live telemetry, capture the pane, check the panels
# are there, press `q`, and check everything stopped. Usage: tests/tmux_smoke.sh [CDPR_BIN]
set -euo pipefail
BIN="${1:-target/debug/cdpr}"
SESSION="cdpr-smoke-$$"
PORT=17691
PREFIX="cdpr_smoke_$$_"
OUT="$(mktemp -d)"
cleanup() { tmux kill-session -t "$SESSION" 2>/dev/null || true; }
trap cleanup EXIT

tmux new-session -d -s "$SESSION" -x 160 -y 48 \
    "$BIN up -l tcp/127.0.0.1:$PORT --iceoryx-prefix $PREFIX --log-dir $OUT/logs; echo EXITED:\$? > $OUT/exit; sleep 30"

need=("Tensions" "Pose" "Sphere rate" "Top view" "Health" "Events")
for _ in $(seq 1 120); do
    tmux capture-pane -p -t "$SESSION" > "$OUT/pane.txt" || true
    ok=1
    for w in "${need[@]}"; do grep -q "$w" "$OUT/pane.txt" || ok=0; done
    # Live: the connection panel says so once telemetry flows.
    grep -qi "live" "$OUT/pane.txt" || ok=0
    [ "$ok" = 1 ] && break
    sleep 0.5
done
cat "$OUT/pane.txt"
for w in "${need[@]}"; do
    grep -q "$w" "$OUT/pane.txt" || { echo "FAIL: panel '$w' not shown"; exit 1; }
done
grep -qi "live" "$OUT/pane.txt" || { echo "FAIL: no live telemetry shown"; exit 1; }

tmux send-keys -t "$SESSION" q
for _ in $(seq 1 60); do [ -f "$OUT/exit" ] && break; sleep 0.5; done
[ -f "$OUT/exit" ] || { echo "FAIL: cdpr up did not exit after q"; exit 1; }
grep -q "EXITED:0" "$OUT/exit" || { echo "FAIL: cdpr up exit status: $(cat "$OUT/exit")"; exit 1; }
for c in core sim bridge; do
    grep -q "stopped" "$OUT/logs/$c.log" || { echo "FAIL: $c did not stop cleanly"; cat "$OUT/logs/$c.log"; exit 1; }
done
echo "tmux smoke test: OK"
