#!/usr/bin/env bash
# The whole test suite: sets up what is missing (scripts/setup.sh, idempotent), then ruff, then pytest.
#   --fast   (first argument) leaves out the tests marked processes, root or slow (pytest.ini): what a
#            developer runs while working, under 2 minutes; the whole suite (no flag) is what CI runs.
#            Without pytest arguments it runs one pytest per core (QMACN_TEST_SHARDS, default nproc).
# Extra arguments go to pytest, e.g. scripts/test.sh -k env -x, scripts/test.sh --fast -x
# pytest's exit code 5 (no tests collected) counts as a failure.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT" || exit 1

SELECT=()
if [[ "${1:-}" == --fast ]]; then
    shift
    SELECT=(-m "not processes and not root and not slow")
fi

"$ROOT/scripts/setup.sh" || exit 1
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh" || exit 1

echo "[test] ruff check"
ruff check . || { echo "[test] FAILED: ruff found problems" >&2; exit 1; }

echo "[test] pytest${SELECT[*]:+ (--fast: ${SELECT[1]})}"
SHARDS=${QMACN_TEST_SHARDS:-$(nproc)}
if [[ ${#SELECT[@]} -gt 0 && $# == 0 && $SHARDS -gt 1 ]]; then
    # --fast without pytest arguments: the test files split into one pytest per core (largest files first,
    # each to the lightest shard); each shard has its own ROS domain ids (conftest.unique_domain_id)
    mapfile -t FILES < <(ls -S test/test_*.py)
    declare -a SHARD_FILES SHARD_SIZE LOGS PIDS
    for ((i = 0; i < SHARDS; i++)); do SHARD_FILES[i]=""; SHARD_SIZE[i]=0; done
    for f in "${FILES[@]}"; do
        lightest=0
        for ((i = 1; i < SHARDS; i++)); do
            (( SHARD_SIZE[i] < SHARD_SIZE[lightest] )) && lightest=$i
        done
        SHARD_FILES[lightest]+=" $f"
        SHARD_SIZE[lightest]=$(( SHARD_SIZE[lightest] + $(stat -c %s "$f") ))
    done
    LOGDIR=$(mktemp -d)
    for ((i = 0; i < SHARDS; i++)); do
        LOGS[i]=$LOGDIR/shard$i.log
        # shellcheck disable=SC2086
        QMACN_TEST_SHARD=$i QMACN_TEST_SHARDS=$SHARDS python -m pytest ${SHARD_FILES[i]} -q -p no:cacheprovider \
            --timeout=900 "${SELECT[@]}" > "${LOGS[i]}" 2>&1 &
        PIDS[i]=$!
    done
    rc=0
    collected=0
    for ((i = 0; i < SHARDS; i++)); do
        wait "${PIDS[i]}"
        shard_rc=$?
        echo "[test] shard $((i + 1))/$SHARDS (exit $shard_rc):"
        cat "${LOGS[i]}"
        [[ $shard_rc == 5 ]] && continue
        collected=1
        (( shard_rc > rc )) && rc=$shard_rc
    done
    rm -rf "$LOGDIR"
    [[ $collected == 0 ]] && rc=5
else
    python -m pytest test -q -p no:cacheprovider --timeout=900 "${SELECT[@]}" "$@"
    rc=$?
fi
if [[ $rc == 5 ]]; then
    echo "[test] FAILED: pytest collected no tests" >&2
    exit 1
fi
exit $rc
