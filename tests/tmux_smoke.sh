#!/usr/bin/env bash
# Smoke test of the terminal UI in a real terminal: start `cdpr up` in a detached tmux
# session, wait until the panels show live telemetry, capture the pane, check the panels
# are there, shrink the window to 80x24 and check the compact layout kept the data, press
# `q`, and check everything stopped. Usage: tests/tmux_smoke.sh [CDPR_BIN]
set -euo pipefail
BIN="${1:-target/debug/cdpr}"
SESSION="cdpr-smoke-$$"
PORT=17691
PREFIX="cdpr_smoke_$$_"
OUT="$(mktemp -d)"
cleanup() { tmux kill-session -t "$SESSION" 2>/dev/null || true; }
trap cleanup EXIT

tmux new-session -d -s "$SESSION" -x 160 -y 48 \
    "$BIN up -l tcp/127.0.0.1:$PORT --iceoryx-prefix $PREFIX --log-dir $OUT/logs --record $OUT/session.mcap; echo EXITED:\$? > $OUT/exit; sleep 30"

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

# A laptop's default terminal, 80x24: the compact layout must still show every panel's
# data (the last cable, the sphere's z rate, the events panel) and the whole key help.
tmux resize-window -t "$SESSION" -x 80 -y 24
small=("C8 " "ωz" "Events" "Top view" "wheel τ" "ijkl uo sphere" "m/s")
for _ in $(seq 1 40); do
    tmux capture-pane -p -t "$SESSION" > "$OUT/pane80.txt" || true
    ok=1
    for w in "${small[@]}"; do grep -qF "$w" "$OUT/pane80.txt" || ok=0; done
    [ "$ok" = 1 ] && break
    sleep 0.25
done
cat "$OUT/pane80.txt"
for w in "${small[@]}"; do
    grep -qF "$w" "$OUT/pane80.txt" || { echo "FAIL: '$w' not shown at 80x24"; exit 1; }
done

# A few seconds more of the session, for the player below.
sleep 3
tmux send-keys -t "$SESSION" q
for _ in $(seq 1 60); do [ -f "$OUT/exit" ] && break; sleep 0.5; done
[ -f "$OUT/exit" ] || { echo "FAIL: cdpr up did not exit after q"; exit 1; }
grep -q "EXITED:0" "$OUT/exit" || { echo "FAIL: cdpr up exit status: $(cat "$OUT/exit")"; exit 1; }
for c in core sim bridge; do
    grep -q "stopped" "$OUT/logs/$c.log" || { echo "FAIL: $c did not stop cleanly"; cat "$OUT/logs/$c.log"; exit 1; }
done

# The player, at 80x24, on the session just recorded: started paused, its header says
# `paused` (not stale or LOST) and the player line shows position / duration; space
# resumes it and the header says `playback` (not live), or `ended` once it is through;
# q ends it.
PSESSION="cdpr-smoke-play-$$"
tmux kill-session -t "$SESSION" 2>/dev/null || true
tmux new-session -d -s "$PSESSION" -x 80 -y 24 \
    "$BIN play $OUT/session.mcap --tui --paused --iceoryx-prefix ${PREFIX}play_; echo EXITED:\$? > $OUT/play_exit; sleep 30"
trap 'tmux kill-session -t "$PSESSION" 2>/dev/null || true' EXIT
pane_has() { grep -qE "$1" "$OUT/play.txt"; }
for _ in $(seq 1 80); do
    tmux capture-pane -p -t "$PSESSION" > "$OUT/play.txt" || true
    pane_has "\[player\] paused" && pane_has "[0-9]+\.[0-9] / [0-9]+\.[0-9] s" && break
    sleep 0.25
done
cat "$OUT/play.txt"
pane_has "\[player\] paused" || { echo "FAIL: the paused player's header does not say paused"; exit 1; }
pane_has "[0-9]+\.[0-9] / [0-9]+\.[0-9] s" || { echo "FAIL: no position / duration"; exit 1; }
if pane_has "stale|LOST"; then echo "FAIL: a paused player shown as stale or lost"; exit 1; fi
tmux send-keys -t "$PSESSION" " "
for _ in $(seq 1 40); do
    tmux capture-pane -p -t "$PSESSION" > "$OUT/play.txt" || true
    pane_has "\[player\] (playback|ended)" && break
    sleep 0.25
done
pane_has "\[player\] (playback|ended)" || { cat "$OUT/play.txt"; echo "FAIL: space did not resume the player (header: playback)"; exit 1; }
if pane_has "\[player\] live"; then echo "FAIL: a recording shown as live"; exit 1; fi
tmux send-keys -t "$PSESSION" q
for _ in $(seq 1 60); do [ -f "$OUT/play_exit" ] && break; sleep 0.5; done
grep -q "EXITED:0" "$OUT/play_exit" 2>/dev/null || { echo "FAIL: cdpr play --tui did not exit cleanly after q"; exit 1; }
echo "tmux smoke test: OK"
