#!/usr/bin/env bash
# Kept for the hint in tests/browser/conftest.py: what the browser tests need
# (Chromium at /usr/bin/chromium and fonts) is installed by the project's
# system script, with the off-screen 3D packages beside them:
#
#   bash scripts/install-system.sh --browser    # as root, or with sudo available
set -euo pipefail
exec bash "$(dirname "$0")/../../scripts/install-system.sh" --browser "$@"
