#!/usr/bin/env bash
# Runs the test suite against the package installed by ./setup.sh.
set -euo pipefail
cd "$(dirname "$0")"
exec .venv/bin/python -m pytest -q "$@"
