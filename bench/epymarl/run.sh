#!/usr/bin/env bash
# slicc against EPyMARL (uoe-agents/epymarl, PyTorch on CPU) on MPE Speaker-Listener: IQL and
# QMIX training steps/s in each, with the same settings, alternating (bench/epymarl/compare.py).
#
#   bench/epymarl/run.sh EPYMARL_CHECKOUT [compare.py options: --steps N --rounds R --out FILE]
#
# EPyMARL runs in a virtual environment of its own, bench/.venv-epymarl, made on first use
# with the part of EPyMARL's requirements.txt that MPE needs (PyTorch from PyPI: a large
# download). slicc's side runs in the Python that has slicc installed with its benchmark extras
# (`pip install ./crates/slicc-py[benchmark]`): `python3` on PATH, or $SLICC_PYTHON.
# A benchmark command, not part of CI.
set -euo pipefail
if [ $# -lt 1 ] || [ ! -f "$1/src/main.py" ]; then
    echo "usage: $0 EPYMARL_CHECKOUT [--steps N] [--rounds R] [--out FILE]" >&2
    echo "  EPYMARL_CHECKOUT: a clone of https://github.com/uoe-agents/epymarl (it has src/main.py)" >&2
    exit 2
fi
epymarl="$(cd "$1" && pwd)"
shift
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/../.venv-epymarl"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    # EPyMARL's requirements.txt, cut to what its MPE runs import: PyYAML unpinned (its 5.3.1
    # does not build on Python 3.11), setuptools below 70 for sacred's pkg_resources, and the
    # last PettingZoo that ships MPE (EPyMARL imports pettingzoo.mpe).
    "$venv/bin/pip" install --quiet torch sacred pyyaml numpy scipy gymnasium \
        "pettingzoo[mpe]==1.24.3" "setuptools<70"
fi
# EPyMARL imports smaclite at start whatever the environment (src/envs/__init__.py), and
# smaclite installs only from GitHub: an empty module stands in for it, used by nothing here.
stub="$here/../.venv-epymarl/stub"
mkdir -p "$stub/smaclite"
touch "$stub/smaclite/__init__.py"
exec "${SLICC_PYTHON:-python3}" "$here/compare.py" --epymarl "$epymarl" \
    --epymarl-python "$venv/bin/python" --stub "$stub" "$@"
