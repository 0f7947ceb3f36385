#!/usr/bin/env bash
# Blender as a Python module (the bpy wheel) in a virtual environment of its own, for
# tests/test_export_blender.py, which runs its interpreter as a subprocess to import the
# exported GLB and BVH. Never in the workbench's environment: bpy's CPython 3.11 wheels
# (4.2-5.0) pin numpy<2, and the workbench needs numpy 2.
#
#   bash scripts/install-blender.sh [VENV]     default: $WORKBENCH_BLENDER_VENV, else /opt/workbench-blender
#
# The tests find the interpreter at $WORKBENCH_BLENDER_PYTHON, by default
# /opt/workbench-blender/bin/python. Nothing is installed when bpy already imports there.
set -euo pipefail
venv="${1:-${WORKBENCH_BLENDER_VENV:-/opt/workbench-blender}}"
if [ -x "$venv/bin/python" ] && "$venv/bin/python" -c "import bpy" >/dev/null 2>&1; then
    echo "install-blender: bpy is already in $venv"
    exit 0
fi
python -m venv "$venv"
"$venv/bin/python" -m pip install --quiet "bpy>=4.2,<5.1"
"$venv/bin/python" -c "import bpy; print('install-blender: Blender', bpy.app.version_string, 'in $venv')"
