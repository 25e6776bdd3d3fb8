#!/usr/bin/env bash
# The UAV fleet as separate ROS 2 processes: sim, one agent per UAV, learner and recorder, on a private
# ROS_DOMAIN_ID with LOCALHOST discovery. Trains for N episodes, then runs M inference episodes, prints
# per-episode progress and a final summary, writes the bag and its analysis (qmacn-analyze), and stops
# every process it started on exit, Ctrl-C or the failure of any of them. See docs/fleet.md.
#
# Usage: scripts/fleet.sh [options]
#   --training N        training episodes (default 3)
#   --inference N       inference episodes afterwards (default 1)
#   --max-steps N       cut every episode to N steps (default 0: the profile's, 180 steps)
#   --profile PATH      profile YAML (default: the embedded config/default.yaml)
#   --uavs M, --users N override the profile's UAVs and users (the map stays; config/scale*.yaml grow it): the
#                       nodes load the written profile OUT/profile.yaml (docs/environment.md "Scale profiles")
#   --agents-per-process K  host K UAVs' agents in each agent process, one node each on one executor
#                       (default ceil(M / cores): about one agent process per core; docs/fleet.md)
#   --seed S            seed of the environment and the networks (default 0)
#   --algo A            the algorithm the learner trains and the agents fly (default qmacn): any name of the
#                       registry qmacn_ros/learning/algorithms.py ALGORITHMS (qmacn, cmarl, the controls)
#   --policy P          the actors' first parameters: trained (the policy shipped in share/qmacn_ros/policies),
#                       untrained (the seed's initial networks) or FILE (a policy file or checkpoint);
#                       default: trained with --training 0 when a shipped policy exists, else untrained
#   --shots S           the agents estimate their quantum actors' expectations from S sampled bitstrings per
#                       decision, as a QPU does (default 0: exact; docs/quantum.md "Shots")
#   --move-timeout S    seconds to wait for a move before it hovers (default: config/fleet.yaml)
#   --step-period S     at least S seconds of wall time per step (default 0: as fast as the agents answer)
#   --wall-time         every node on wall time (use_sim_time false); default: simulated time, the sim's
#                       /clock (docs/fleet.md "Simulated time"), for every node started here
#   --out DIR           run folder (default runs/fleet-<UTC time>)
#   --domain-id ID      ROS_DOMAIN_ID (default: a random one in 101..200)
#   --timeout S         give up (exit 124) after S seconds of wall time (default 900)
#   --no-record         do not start the recorder (and do not analyse)
#   --no-analyze        record but do not run qmacn-analyze
#   --foxglove [PORT]   serve the live fleet to the Foxglove app over its WebSocket protocol on 127.0.0.1:PORT
#                       (default 8765; config/fleet.yaml foxglove_bridge; docs/fleet.md "Live view in Foxglove")
#   --sync MODE         episode (default: episode e+1 runs on the parameters learned after e; one seed,
#                       one run) or async (parameters are used whenever they arrive)
#   --respawn-delay S   restart a crashed agent, learner or recorder after S seconds (default 1)
#   --max-respawns N    restart each of them at most N times (default 3; 0: a crash fails the run)
#   --keys DIR          the fleet's keys (qmacn-keys DIR; default: new ones in OUT/keys)
#   --no-auth           switch message authentication off (docs/fleet.md "Authentication")
#   --hosts             run as separate hosts: a ground host (sim, learner, recorder) and one host per UAV
#                       (its agent), each a network namespace on a bridge; needs root (docs/fleet.md "Hosts")
#   --discovery MODE    with --hosts: subnet (multicast discovery, default) or static (ROS_STATIC_PEERS only)
#   --repair MODE       with --hosts: fast (5 ms DDS heartbeats, default) or default (Fast DDS's 3 s)
#   --loss PCT          with --hosts: drop PCT % of each UAV host's UDP datagrams, both ways (nftables)
#   --link-flap M:T1-T2 with --hosts: UAV M's link down from T1 to T2 s after the sim saw every peer (repeatable)
#   -h, --help          this text
# Exit status: 0 done, 1 a process failed, 2 bad usage or a node's refused configuration, 124 timeout, 130 interrupted.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TRAINING=3 INFERENCE=1 MAX_STEPS=0 PROFILE="" SEED=0 SHOTS=0 MOVE_TIMEOUT="" STEP_PERIOD="" OUT="" DOMAIN_ID=""
TIMEOUT=900 RECORD=1 ANALYZE=1 AUTH=1 KEYS="" RESPAWN_DELAY=1 MAX_RESPAWNS=3 SYNC=episode SIM_TIME=true
FOXGLOVE="" HOSTS=0 DISCOVERY=subnet REPAIR=fast LOSS=0 FLAPS=() HOSTS_STATE=""
UAVS="" USERS="" PER_PROCESS="" POLICY="" POLICY_FILE=""  # --policy: qmacn_ros/interface/policy_file.py, tools/policy_check.py
ALGO=qmacn  # --algo: checked against the registry by the policy check below (it imports the registry anyway)

say() { printf '\033[1m[fleet]\033[0m %s\n' "$*"; }
die() { printf '[fleet] error: %s\n' "$*" >&2; exit 2; }
usage() { sed -n '2,/^# Exit status/s/^# \{0,1\}//p' "${BASH_SOURCE[0]}"; }
is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
is_number() { [[ "$1" =~ ^[0-9]+([.][0-9]+)?$ ]]; }

while (($#)); do
    case "$1" in
        --training) TRAINING="${2:-}"; shift 2 || die "--training needs a value";;
        --inference) INFERENCE="${2:-}"; shift 2 || die "--inference needs a value";;
        --max-steps) MAX_STEPS="${2:-}"; shift 2 || die "--max-steps needs a value";;
        --profile) PROFILE="${2:-}"; shift 2 || die "--profile needs a value";;
        --uavs) UAVS="${2:-}"; shift 2 || die "--uavs needs a value";;
        --users) USERS="${2:-}"; shift 2 || die "--users needs a value";;
        --agents-per-process) PER_PROCESS="${2:-}"; shift 2 || die "--agents-per-process needs a value";;
        --seed) SEED="${2:-}"; shift 2 || die "--seed needs a value";;
        --algo) ALGO="${2:-}"; shift 2 || die "--algo needs a value";;
        --policy) POLICY="${2:-}"; shift 2 || die "--policy needs a value";;
        --move-timeout) MOVE_TIMEOUT="${2:-}"; shift 2 || die "--move-timeout needs a value";;
        --shots) SHOTS="${2:-}"; shift 2 || die "--shots needs a value";;
        --step-period) STEP_PERIOD="${2:-}"; shift 2 || die "--step-period needs a value";;
        --out) OUT="${2:-}"; shift 2 || die "--out needs a value";;
        --domain-id) DOMAIN_ID="${2:-}"; shift 2 || die "--domain-id needs a value";;
        --timeout) TIMEOUT="${2:-}"; shift 2 || die "--timeout needs a value";;
        --no-record) RECORD=0; shift;;
        --no-analyze) ANALYZE=0; shift;;
        --wall-time) SIM_TIME=false; shift;;
        --foxglove) FOXGLOVE=8765; shift; if [[ "${1:-}" =~ ^[0-9]+$ ]]; then FOXGLOVE="$1"; shift; fi;;
        --sync) SYNC="${2:-}"; shift 2 || die "--sync needs a value";;
        --respawn-delay) RESPAWN_DELAY="${2:-}"; shift 2 || die "--respawn-delay needs a value";;
        --max-respawns) MAX_RESPAWNS="${2:-}"; shift 2 || die "--max-respawns needs a value";;
        --keys) KEYS="${2:-}"; shift 2 || die "--keys needs a value";;
        --no-auth) AUTH=0; shift;;
        --hosts) HOSTS=1; shift;;
        --discovery) DISCOVERY="${2:-}"; shift 2 || die "--discovery needs a value";;
        --loss) LOSS="${2:-}"; shift 2 || die "--loss needs a value";;
        --repair) REPAIR="${2:-}"; shift 2 || die "--repair needs a value";;
        --link-flap) FLAPS+=("${2:-}"); shift 2 || die "--link-flap needs a value";;
        -h|--help) usage; exit 0;;
        *) usage >&2; die "unknown option: $1";;
    esac
done
is_uint "$TRAINING" || die "--training must be a whole number, got '$TRAINING'"
is_uint "$INFERENCE" || die "--inference must be a whole number, got '$INFERENCE'"
((TRAINING + INFERENCE > 0)) || die "--training plus --inference must be at least 1"
is_uint "$MAX_STEPS" || die "--max-steps must be a whole number, got '$MAX_STEPS'"
is_uint "$SEED" || die "--seed must be a whole number, got '$SEED'"
[[ -z "$UAVS" ]] || is_uint "$UAVS" || die "--uavs must be a whole number, got '$UAVS'"
[[ -z "$USERS" ]] || is_uint "$USERS" || die "--users must be a whole number, got '$USERS'"
[[ -z "$PER_PROCESS" ]] || { is_uint "$PER_PROCESS" && ((PER_PROCESS >= 1)); } || die "--agents-per-process must be a whole number >= 1, got '$PER_PROCESS'"
is_uint "$SHOTS" || die "--shots must be a whole number of shots (0: exact), got '$SHOTS'"
is_uint "$TIMEOUT" || die "--timeout must be a whole number of seconds, got '$TIMEOUT'"
is_uint "$RESPAWN_DELAY" || die "--respawn-delay must be a whole number of seconds, got '$RESPAWN_DELAY'"
[[ "$SYNC" == episode || "$SYNC" == async ]] || die "--sync must be episode or async, got '$SYNC'"
[[ -z "$FOXGLOVE" ]] || ((FOXGLOVE >= 1 && FOXGLOVE <= 65535)) || die "--foxglove PORT must be a TCP port (1..65535), got '$FOXGLOVE'"
is_uint "$MAX_RESPAWNS" || die "--max-respawns must be a whole number, got '$MAX_RESPAWNS'"
[[ -z "$MOVE_TIMEOUT" ]] || is_number "$MOVE_TIMEOUT" || die "--move-timeout must be a number, got '$MOVE_TIMEOUT'"
[[ -z "$STEP_PERIOD" ]] || is_number "$STEP_PERIOD" || die "--step-period must be a number, got '$STEP_PERIOD'"
if [[ -n "$DOMAIN_ID" ]]; then
    is_uint "$DOMAIN_ID" && ((DOMAIN_ID <= 232)) || die "--domain-id must be in 0..232, got '$DOMAIN_ID'"
else
    DOMAIN_ID=$((101 + RANDOM % 100))
fi
if ((HOSTS)); then  # hosts: qmacn_ros/tools/hosts.py
    ((EUID == 0)) || die "--hosts makes a network namespace per host: it needs root (the one-host mode does not)"
    [[ -z "$FOXGLOVE" ]] || die "--foxglove serves on this host's loopback, which the ground host's namespace does not share"
    [[ "$DISCOVERY" == subnet || "$DISCOVERY" == static ]] || die "--discovery must be subnet or static, got '$DISCOVERY'"
    [[ "$REPAIR" == fast || "$REPAIR" == default ]] || die "--repair must be fast or default, got '$REPAIR'"
    is_number "$LOSS" && awk -v p="$LOSS" 'BEGIN { exit !(p < 100) }' || die "--loss must be a percentage below 100, got '$LOSS'"
    for spec in "${FLAPS[@]}"; do
        [[ "$spec" =~ ^([0-9]+):([0-9]+([.][0-9]+)?)-([0-9]+([.][0-9]+)?)$ ]] \
            && awk -v a="${BASH_REMATCH[2]}" -v b="${BASH_REMATCH[4]}" 'BEGIN { exit !(a < b) }' \
            || die "--link-flap wants M:T1-T2 with T1 < T2 (seconds), got '$spec'"
    done
elif [[ "$LOSS" != 0 || ${#FLAPS[@]} -gt 0 || "$DISCOVERY" != subnet || "$REPAIR" != fast ]]; then
    die "--loss, --link-flap, --discovery and --repair need --hosts"
fi
if [[ -n "$PROFILE" ]]; then
    [[ -f "$PROFILE" ]] || die "profile not found: $PROFILE"
    PROFILE="$(cd "$(dirname "$PROFILE")" && pwd)/$(basename "$PROFILE")"
fi

# --- set up (idempotent) and enter the environment ----------------------------------------------
EXE_DIR="$ROOT/install/qmacn_ros/lib/qmacn_ros"
if [[ ! -x "$ROOT/.venv/bin/python" || ! -f "$ROOT/install/setup.bash" || ! -x "$EXE_DIR/sim" ]]; then
    say "no set-up found: running scripts/setup.sh"
    "$ROOT/scripts/setup.sh"
fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
export ROS_DOMAIN_ID="$DOMAIN_ID" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONUNBUFFERED=1
unset ROS_LOCALHOST_ONLY

OUT="${OUT:-$ROOT/runs/fleet-$(date -u +%Y%m%d-%H%M%S)}"
mkdir -p "$OUT/logs"
OUT="$(cd "$OUT" && pwd)"
: > "$OUT/pids"
PARAMS="$ROOT/config/fleet.yaml"
LAYOUT_ARGS=(--profile "$PROFILE" --agents-per-process "${PER_PROCESS:-0}")  # qmacn_ros/tools/fleet_layout.py
[[ -z "$UAVS$USERS" ]] || LAYOUT_ARGS+=(--write "$OUT/profile.yaml" ${UAVS:+--uavs "$UAVS"} ${USERS:+--users "$USERS"})
mapfile -t LAYOUT < <(python -m qmacn_ros.tools.fleet_layout "${LAYOUT_ARGS[@]}" || echo "FAILED")
[[ "${LAYOUT[-1]}" != FAILED ]] || die "cannot lay out the fleet (see above)"
read -r N_UAVS PER_PROCESS <<< "${LAYOUT[0]}"
[[ -z "$UAVS$USERS" ]] || PROFILE="$OUT/profile.yaml"
for spec in "${FLAPS[@]}"; do ((${spec%%:*} < N_UAVS)) || die "--link-flap UAV must be below $N_UAVS: '$spec'"; done
policy_rc=0  # check --algo, resolve --policy and load it into the algorithm's actors as the learner will: exit 2
POLICY_FILE="$(python -m qmacn_ros.tools.policy_check check "${POLICY:-default}" --profile "$PROFILE" \
    --training "$TRAINING" --algo "$ALGO" --write "$OUT/policy.json" 2> "$OUT/logs/policy.log")" || policy_rc=$?
if ((policy_rc)); then
    cat "$OUT/logs/policy.log" >&2; die "cannot fly --policy ${POLICY:-default} with --algo $ALGO (see above)"
fi
if ((SHOTS > 0)); then  # shots are a quantum actor's: the registry says which algorithms fly one
    python -c 'import sys; from qmacn_ros.learning.algorithms import ALGORITHMS
sys.exit(ALGORITHMS[sys.argv[1]].actor != "quantum")' "$ALGO" \
        || die "--shots applies to quantum actors; --algo $ALGO flies classical ones"
    say "the agents estimate their actors' expectations from $SHOTS shots per decision"
fi
AUTH_ARGS=(-p "authenticate:=false")  # authentication (qmacn_ros/fleet/auth.py): keys per run unless --keys
if ((AUTH)); then
    if [[ -z "$KEYS" ]]; then
        KEYS="$OUT/keys"; python -m qmacn_ros.tools.keys "$KEYS" --uavs "$N_UAVS" > /dev/null || die "cannot make keys"
    fi
    [[ -d "$KEYS" ]] || die "key folder not found: $KEYS"
    python -m qmacn_ros.tools.keys "$KEYS" --new-run > /dev/null || die "cannot start a run on $KEYS"  # run.id
    AUTH_ARGS=(-p "authenticate:=true" -p "key_dir:=$(cd "$KEYS" && pwd)")
fi

if command -v ros2 >/dev/null 2>&1; then
    LAUNCH=(ros2 run qmacn_ros)  # a system ROS 2 install
else
    LAUNCH=()                    # pip-only: the installed executables, what ros2 run would resolve
fi
executable() { if ((${#LAUNCH[@]})); then echo "$1"; else echo "$EXE_DIR/$1"; fi; }
# Children die with this script even if it is SIGKILLed (parent-death signal), where setpriv exists.
PDEATH=()
if setpriv --help 2>/dev/null | grep -q -- --pdeathsig; then PDEATH=(setpriv --pdeathsig TERM --); fi

# --- process management --------------------------------------------------------------------------
set -m  # every child gets its own process group: signals reach it and whatever it spawned
NAMES=() PIDS=()
declare -A CMDS=() RESPAWNS=() DUE=()  # per process: its command (for a restart), restarts, restart time
start() {  # start NAME EXE ARGS...: run EXE in the background, output to logs/NAME.log (a restart: same NAME)
    local name="$1" exe; exe="$(executable "$2")"; CMDS[$name]="$(printf '%q ' "${@:2}")"; shift 2
    local host=()  # with --hosts: ip netns exec <its host> env <its discovery settings>
    [[ -z "$HOSTS_STATE" ]] || mapfile -t host < <(python -m qmacn_ros.tools.hosts prefix --state "$HOSTS_STATE" --process "$name")
    local clock=()  # every ROS node on the sim's /clock (or on wall time: --wall-time)
    [[ " $* " != *" --ros-args "* ]] || clock=(-p "use_sim_time:=$SIM_TIME")
    "${PDEATH[@]}" "${host[@]}" "${LAUNCH[@]}" "$exe" "$@" "${clock[@]}" >> "$OUT/logs/$name.log" 2>&1 &
    echo "$name $!" >> "$OUT/pids"  # for whoever needs to check on them (the tests)
    local i
    for i in "${!NAMES[@]}"; do [[ "${NAMES[$i]}" == "$name" ]] && { PIDS[$i]=$!; return; }; done
    NAMES+=("$name") PIDS+=("$!")
}
respawn() {  # respawn NAME: start it again as before; a recorder continues the bag in a new file
    local name="$1" args
    eval "args=(${CMDS[$name]})"
    [[ "$name" == recorder ]] && args+=(-p "append:=true")
    printf '\n[fleet] ---- restart %s of %s at %s ----\n' "${RESPAWNS[$name]}" "$name" "$(date -u +%T)" >> "$OUT/logs/$name.log"
    start "$name" "${args[@]}"
    say "RESTARTED: $name (restart ${RESPAWNS[$name]} of at most $MAX_RESPAWNS), pid ${PIDS[-1]}"
}
alive() { kill -0 "$1" 2>/dev/null; }
stop_all() {  # SIGINT (nodes close bags and checkpoints), then SIGTERM, then SIGKILL
    local sig pid i waited prev=INT
    for sig in INT TERM KILL; do
        local any=0
        for pid in "${PIDS[@]}"; do
            if alive "$pid"; then any=1; kill "-$sig" -- "-$pid" 2>/dev/null || kill "-$sig" "$pid" 2>/dev/null || true; fi
        done
        ((any)) || break
        [[ $sig == INT ]] || say "still running after SIG$prev: sending SIG$sig"
        prev=$sig
        for ((waited = 0; waited < 100; waited++)); do  # up to 10 s per signal
            any=0
            for pid in "${PIDS[@]}"; do alive "$pid" && any=1; done
            ((any)) || break
            sleep 0.1
        done
    done
    for i in "${!PIDS[@]}"; do wait "${PIDS[$i]}" 2>/dev/null || true; done
}
CLEANED=0
cleanup() {
    ((CLEANED)) && return
    CLEANED=1
    if ((${#PIDS[@]})); then stop_all; fi
    [[ -z "$HOSTS_STATE" ]] || python -m qmacn_ros.tools.hosts down --state "$HOSTS_STATE" || true
}
trap cleanup EXIT
trap 'say "interrupted: stopping every process"; cleanup; exit 130' INT TERM HUP
if ((HOSTS)); then
    HOSTS_STATE="$OUT/hosts.json"
    python -m qmacn_ros.tools.hosts up --run "f$$" --uavs "$N_UAVS" --discovery "$DISCOVERY" --loss "$LOSS" \
        --repair "$REPAIR" --agents-per-process "$PER_PROCESS" --state "$HOSTS_STATE" || { say "FAILED: could not make the hosts"; exit 1; }
fi

# --- start the fleet -----------------------------------------------------------------------------
say "run folder $OUT; ROS_DOMAIN_ID=$ROS_DOMAIN_ID; $N_UAVS UAVs; $ALGO; $TRAINING training + $INFERENCE inference episodes"
say "agents: $((${#LAYOUT[@]} - 1)) processes of up to $PER_PROCESS UAVs (--agents-per-process)"
say "executables: ${LAUNCH[*]:-$EXE_DIR}; authentication $( ((AUTH)) && echo "on, keys in $KEYS" || echo off)"
say "time: $([[ $SIM_TIME == true ]] && echo "simulated (use_sim_time, the sim's /clock)" || echo "wall clock (--wall-time)")"
COMMON=(-p "seed:=$SEED" "${AUTH_ARGS[@]}")
[[ -n "$PROFILE" ]] && COMMON+=(-p "profile:=$PROFILE")  # else the nodes' embedded default
sed 's/^/[fleet] /' "$OUT/logs/policy.log"
LEARNER_ARGS=(-p "algo:=$ALGO" -p "training_episodes:=$TRAINING")  # its buffer holds what the run trains on
[[ -z "$POLICY_FILE" ]] || LEARNER_ARGS+=(-p "policy_file:=$POLICY_FILE")
start learner learner --ros-args --params-file "$PARAMS" "${COMMON[@]}" -p "checkpoint_path:=$OUT/learner.pt" \
    "${LEARNER_ARGS[@]}"
if [[ -n "$POLICY_FILE" ]]; then  # the file's parameters are v1: published before any agent or the sim starts
    until grep -q '\[learner\]: policy_file: ' "$OUT/logs/learner.log" 2>/dev/null; do
        if ! alive "${PIDS[-1]}"; then
            rc=0; wait "${PIDS[-1]}" || rc=$?
            say "FAILED: the learner exited (status $rc) while loading $POLICY_FILE; last lines of its log:"
            tail -n 15 "$OUT/logs/learner.log" >&2 || true
            exit $((rc == 2 ? 2 : 1))
        fi
        ((SECONDS < TIMEOUT)) || { say "FAILED: the learner did not load $POLICY_FILE in $TIMEOUT s"; exit 124; }
        sleep 0.2
    done
fi
if ((RECORD)); then
    if [[ -x "$EXE_DIR/recorder" ]]; then
        REC_ARGS=(-p "bag_path:=$OUT/bag" -p "n_uavs:=$N_UAVS" "${AUTH_ARGS[@]}")
        [[ -n "$PROFILE" ]] && REC_ARGS+=(-p "profile:=$PROFILE")  # sizes what it writes (fleet/recorded_limits.py)
        start recorder recorder --ros-args --params-file "$PARAMS" "${REC_ARGS[@]}"
    else
        say "no recorder executable: running without a bag"; RECORD=0
    fi
fi
if [[ -n "$FOXGLOVE" ]]; then  # the live view: qmacn_ros/nodes/foxglove_bridge.py
    start foxglove foxglove_bridge --ros-args --params-file "$PARAMS" -p "port:=$FOXGLOVE"
    say "Foxglove: open a Foxglove WebSocket connection to ws://127.0.0.1:$FOXGLOVE (log: $OUT/logs/foxglove.log)"
fi
for process in "${LAYOUT[@]:1}"; do  # agent_<m> (one UAV: its namespace, uav_id) or agents_<a>-<b> (--uav-ids)
    read -r name ids <<< "$process"
    # the params file first: rclpy applies its /**/agent entries before the -p values only in that order
    HOSTED=(--uav-ids "$ids" --ros-args --params-file "$PARAMS")  # a node per UAV in /fleet/uav_<m> (nodes/container.py)
    [[ "$name" == agents_* ]] || HOSTED=(--ros-args --params-file "$PARAMS" -r "__ns:=/fleet/uav_$ids" -p "uav_id:=$ids")
    start "$name" agent "${HOSTED[@]}" "${COMMON[@]}" -p "algo:=$ALGO" -p "shots:=$SHOTS" \
        -p "move_readers:=$((1 + RECORD))"  # the sim and the recorder: a restarted agent's first move reaches both
done
SIM_ARGS=(--ros-args --params-file "$PARAMS" "${COMMON[@]}" -p "training_episodes:=$TRAINING"
          -p "inference_episodes:=$INFERENCE" -p "max_steps_per_episode:=$MAX_STEPS"
          -p "summary_path:=$OUT/summary.json" -p "sync:=$SYNC" -p "wait_for_recorder:=$([[ $RECORD == 1 ]] && echo true || echo false)")
[[ -n "$MOVE_TIMEOUT" ]] && SIM_ARGS+=(-p "move_timeout_s:=$MOVE_TIMEOUT")
[[ -n "$STEP_PERIOD" ]] && SIM_ARGS+=(-p "step_period_s:=$STEP_PERIOD")
start sim sim "${SIM_ARGS[@]}"
SIM_PID="${PIDS[-1]}"
for spec in "${FLAPS[@]}"; do  # each stays up (restoring the link when stopped) like the other children
    "${PDEATH[@]}" python -m qmacn_ros.tools.hosts flap --state "$HOSTS_STATE" --spec "$spec" --after-log "$OUT/logs/sim.log" \
        --pattern "every peer is up" > "$OUT/logs/flap_${spec%%:*}.log" 2>&1 &
    NAMES+=("flap_${spec%%:*}") PIDS+=("$!")
    echo "flap_${spec%%:*} $!" >> "$OUT/pids"
done
say "started ${#PIDS[@]} processes (logs in $OUT/logs); waiting for the sim"

# --- watch: progress, failures, timeout -------------------------------------------------------------
printed=0 started=$SECONDS
while alive "$SIM_PID"; do
    lines="$(grep -E '\[sim\]: (episode [0-9]+ \[|done:|startup timeout)' "$OUT/logs/sim.log" 2>/dev/null || true)"
    if [[ -n "$lines" ]]; then
        total="$(printf '%s\n' "$lines" | wc -l)"
        if ((total > printed)); then
            printf '%s\n' "$lines" | tail -n "$((total - printed))" | sed -E 's/^.*\[sim\]: /[fleet]   /'
            printed=$total
        fi
    fi
    for i in "${!PIDS[@]}"; do
        name="${NAMES[$i]}"
        if [[ -n "${DUE[$name]:-}" ]]; then  # a crashed process waits for its restart
            if ((SECONDS >= ${DUE[$name]})); then unset "DUE[$name]"; respawn "$name"; fi
        elif [[ "${PIDS[$i]}" != "$SIM_PID" ]] && ! alive "${PIDS[$i]}"; then
            rc=0; wait "${PIDS[$i]}" || rc=$?
            if ((rc == 2)); then  # a configuration error (nodes/common.py): a restart would fail the same way
                say "FAILED: $name refused its configuration (status 2); last lines of its log:"
                tail -n 15 "$OUT/logs/$name.log" >&2 || true
                exit 2
            fi
            if [[ "$name" != flap_* ]] && ((${RESPAWNS[$name]:-0} < MAX_RESPAWNS)); then  # as launch's respawn
                RESPAWNS[$name]=$((${RESPAWNS[$name]:-0} + 1)) DUE[$name]=$((SECONDS + RESPAWN_DELAY))
                echo "$name $rc $(date -u +%T)" >> "$OUT/restarts"
                say "CRASHED: $name exited (status $rc); restarting it in $RESPAWN_DELAY s; last lines of its log:"
                tail -n 5 "$OUT/logs/$name.log" || true
                continue
            fi
            say "FAILED: $name exited (status $rc) before the run ended; last lines of its log:"
            tail -n 15 "$OUT/logs/$name.log" >&2 || true
            exit 1
        fi
    done
    if ((SECONDS - started > TIMEOUT)); then say "FAILED: no result after $TIMEOUT s"; exit 124; fi
    sleep 0.5
done
rc=0; wait "$SIM_PID" || rc=$?
grep -E '\[sim\]: (episode [0-9]+ \[|done:)' "$OUT/logs/sim.log" | tail -n +"$((printed + 1))" \
    | sed -E 's/^.*\[sim\]: /[fleet]   /' || true
if ((rc != 0)) || [[ ! -f "$OUT/summary.json" ]]; then
    say "FAILED: the sim exited with status $rc; last lines of its log:"
    tail -n 15 "$OUT/logs/sim.log" >&2 || true
    exit 1
fi
sleep 1  # let the recorder take the last messages
cleanup  # SIGINT: the learner writes its checkpoint, the recorder closes the bag

# --- summary and analysis ----------------------------------------------------------------------------
python - "$OUT/summary.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"[fleet] summary: {s['episodes']} episodes, {s['steps']} steps in {s['wall_s']:.1f} s "
      f"({s['steps_per_s']:.1f} steps/s), step latency p50 {s['latency_p50_ms']:.2f} ms "
      f"p99 {s['latency_p99_ms']:.2f} ms, {s['move_timeouts']} move timeouts, "
      f"newest policy v{s['newest_policy_version']}")
print(f"[fleet] sync {s.get('sync', '?')}: {s.get('sync_wait_s', 0):.1f} s waited at episode boundaries "
      f"({s.get('sync_timeouts', 0)} timeouts); recorder backpressure {s.get('backpressure_wait_s', 0):.1f} s "
      f"({s.get('backpressure_timeouts', 0)} silences); restarts the sim saw: {s.get('restarts_seen') or 'none'}")
print(f"[fleet] {'episode':>7} {'mode':>9} {'reward':>9} {'support':>8} {'QoS':>8} {'energy kJ':>9} {'policy':>6}")
for e in s["per_episode"]:
    print(f"[fleet] {e['episode']:>7} {e['mode']:>9} {e['total_reward']:>9.4f} {e['mean_support_rate']:>8.3f} "
          f"{e['mean_total_qos']:>8.3f} {e['energy_consumed_j'] / 1e3:>9.1f} {'v' + str(e['policy_version']):>6}")
EOF
if [[ -n "$POLICY_FILE" ]]; then  # every episode flew the file's parameters (v1) or what was trained from them
    python - "$OUT/summary.json" "$POLICY_FILE" <<'EOF' || exit 1
import json, sys
s = json.load(open(sys.argv[1]))
v0 = [e["episode"] for e in s["per_episode"] if e["policy_version"] < 1]
if v0:
    sys.exit(f"[fleet] FAILED: episodes {v0} flew the seed's initial parameters (v0), not {sys.argv[2]}")
print(f"[fleet] policy: every episode flew {sys.argv[2]} (v1) or parameters trained from it")
EOF
fi
if [[ -s "$OUT/restarts" ]]; then
    say "restarts (process, exit status, UTC time; also in $OUT/restarts and the logs):"
    sed 's/^/[fleet]   /' "$OUT/restarts"
fi
if ((RECORD)) && [[ -d "$OUT/bag" ]]; then
    say "bag: $OUT/bag"
    if ((ANALYZE)) && command -v qmacn-analyze >/dev/null 2>&1; then
        KEYS_ARG=(); ((AUTH)) && KEYS_ARG=(--keys "$KEYS")  # trust only the metrics the sim signed
        arc=0; qmacn-analyze "$OUT/bag" --out "$OUT/analysis" "${KEYS_ARG[@]}" > "$OUT/logs/analyze.log" 2>&1 || arc=$?
        if ((arc == 0)); then
            say "analysis: $OUT/analysis (every step recorded, every episode matches the live metrics)"
        elif ((arc == 3 && ${RESPAWNS[recorder]:-0} > 0)); then  # a dead recorder cannot record
            say "analysis: $OUT/analysis reports gaps, as expected after the recorder's restart:"
            grep -E "^  [A-Za-z]+: [0-9]+ of [0-9]+ expected" "$OUT/logs/analyze.log" | sed 's/^/[fleet] /' || true
        else
            say "qmacn-analyze failed with status $arc (see $OUT/logs/analyze.log)"; exit 1
        fi
    fi
fi
say "done: $OUT"
