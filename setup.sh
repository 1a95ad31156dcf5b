#!/usr/bin/env bash
# Sets up mpsflow on a fresh Debian/Ubuntu machine and runs the main job.
#   ./setup.sh               install everything, then run the default case
#   ./setup.sh --install-only  install only (what CI does)
# System packages come from apt, Python packages from PyPI into ./.venv.
set -euo pipefail
cd "$(dirname "$0")"

install_only=0
[[ "${1:-}" == "--install-only" ]] && install_only=1

need=()
command -v g++ >/dev/null || need+=(g++)
command -v python3 >/dev/null || need+=(python3)
python3 -c "import venv, ensurepip" 2>/dev/null || need+=(python3-venv)
python3 - <<'PY' 2>/dev/null || need+=(python3-dev)
import sysconfig, os, sys
sys.exit(0 if os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")) else 1)
PY
if ((${#need[@]})); then
  echo "installing system packages: ${need[*]}"
  sudo=""; [[ $(id -u) -ne 0 ]] && sudo="sudo"
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q "${need[@]}"
fi

[[ -x .venv/bin/python ]] || python3 -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# Builds the C++ core (CMake + nanobind, fetched by pip) and installs the package.
.venv/bin/python -m pip install -q ".[test]"
echo "mpsflow installed in $(pwd)/.venv ($(.venv/bin/mpsflow --version))"

if ((install_only)); then exit 0; fi
out="results/dambreak2d"
[[ -e "$out" ]] && out="results/dambreak2d-$(date +%Y%m%d-%H%M%S)"
.venv/bin/mpsflow run dambreak2d --out "$out"
echo "open $out/dambreak2d.pvd in ParaView; summary in $out/summary.json"
