#!/usr/bin/env bash
# The whole test suite: sets up what is missing (scripts/setup.sh, idempotent), then ruff, then pytest.
# Extra arguments go to pytest, e.g. scripts/test.sh -k env -x
# pytest's exit code 5 (no tests collected) counts as a failure.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT" || exit 1

"$ROOT/scripts/setup.sh" || exit 1
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh" || exit 1

echo "[test] ruff check"
ruff check . || { echo "[test] FAILED: ruff found problems" >&2; exit 1; }

echo "[test] pytest"
python -m pytest test -q -p no:cacheprovider --timeout=900 "$@"
rc=$?
if [[ $rc == 5 ]]; then
    echo "[test] FAILED: pytest collected no tests" >&2
    exit 1
fi
exit $rc
