#!/usr/bin/env bash
# The whole test suite: sets up what is missing (scripts/setup.sh, idempotent), then ruff, then pytest.
#   --fast   (first argument) leaves out the tests marked processes, root or slow (pytest.ini): what a
#            developer runs while working, under 2 minutes; the whole suite (no flag) is what CI runs.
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
python -m pytest test -q -p no:cacheprovider --timeout=900 "${SELECT[@]}" "$@"
rc=$?
if [[ $rc == 5 ]]; then
    echo "[test] FAILED: pytest collected no tests" >&2
    exit 1
fi
exit $rc
