#!/usr/bin/env bash
# Refresh requirements.lock: every dependency of pyproject.toml (and its "test" extra) at
# the newest release the ranges admit, for CPython 3.11 on x86-64 Linux. Needs uv
# (`python3 -m pip install uv`); pip alone installs from the lock.
#
#     bash scripts/lock.sh            # then: python3 -m pip install -c requirements.lock -e ".[test]"
set -euo pipefail
cd "$(dirname "$0")/.."
header=$(sed -n '1,/^# Refresh/p' requirements.lock)
uv pip compile pyproject.toml --extra test --python-version 3.11 \
  --python-platform x86_64-manylinux_2_28 --no-header --quiet -o requirements.lock.new
{ printf '%s\n' "$header"; cat requirements.lock.new; } > requirements.lock
rm requirements.lock.new
echo "requirements.lock: $(grep -c '==' requirements.lock) pinned packages"
