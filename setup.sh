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

# The CUDA backend needs nvcc at build time (not a GPU). Without one on the
# machine, take CUDA 13.0's nvcc and CCCL from PyPI into the venv.
# MPSFLOW_CUDA=ON (CI) makes a failing CUDA build fail the set-up.
cuda_mode="${MPSFLOW_CUDA:-AUTO}"
if [[ "$cuda_mode" != "OFF" && -z "${CUDACXX:-}" ]] && ! command -v nvcc >/dev/null; then
  if .venv/bin/python -m pip install -q "cuda-toolkit[nvcc,cccl]==13.0.3.0"; then
    cu=$(.venv/bin/python -c "import nvidia, os; print(os.path.join(list(nvidia.__path__)[0], 'cu13'))")
    ln -sfn lib "$cu/lib64"                                   # CMake 3.25 looks for lib64
    [[ -e "$cu/lib/libcudart.so" ]] || ln -s libcudart.so.13 "$cu/lib/libcudart.so"
    export CUDACXX="$cu/bin/nvcc" CUDAToolkit_ROOT="$cu"
  elif [[ "$cuda_mode" == "ON" ]]; then
    echo "setup.sh: MPSFLOW_CUDA=ON but nvcc could not be installed" >&2; exit 1
  else
    echo "setup.sh: no nvcc; building without the CUDA backend" >&2
  fi
fi
# Builds the C++ core (CMake + nanobind, fetched by pip) and installs the package.
.venv/bin/python -m pip install -q -C cmake.define.MPSFLOW_CUDA="$cuda_mode" ".[test]"
.venv/bin/python -c "import mpsflow._core as c, sys; print('CUDA backend:', 'absent' if 'built without' in c.cuda_unavailable_reason() else 'built')"
echo "mpsflow installed in $(pwd)/.venv ($(.venv/bin/mpsflow --version))"

if ((install_only)); then exit 0; fi
# The main job: the flagship dam break through the 90-degree bend, 0.58 m level,
# at a coarse l0 = 0.06 m (39,009 particles; about 10 minutes on two cores).
out="results/bend"
[[ -e "$out" ]] && out="results/bend-$(date +%Y%m%d-%H%M%S)"
.venv/bin/mpsflow study bend --levels 0.58 --spacing 0.06 --out "$out"
echo "figures and tables in $out (start with $out/README.md); particles for ParaView in $out/level_0.58/"
