#!/usr/bin/env bash
# Installs PyTorch from PyPI into bench/.venv (once; a large download) and runs the PyTorch peer of `slicc bench`.
# Used by `slicc bench --peer`; not part of CI.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet --upgrade pip
    "$venv/bin/pip" install --quiet numpy torch
fi
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
exec "$venv/bin/python" "$here/peer_pytorch.py" "$@"
