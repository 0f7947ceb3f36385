#!/usr/bin/env bash
# The Debian packages the workbench needs beyond pip, on a fresh machine.
#
#   bash scripts/install-system.sh             # off-screen 3D (pyvista/VTK), the grading sandbox
#   bash scripts/install-system.sh --browser   # that, plus Chromium and fonts for tests/browser/
#
# Off-screen 3D: VTK renders without a display through EGL and Mesa's
# software rasterizer: libegl1 (the EGL loader), libegl-mesa0 (Mesa's EGL),
# libgl1-mesa-dri (the drivers, llvmpipe included) and libgl1 (the GL
# dispatcher, for VTK's X window where a display exists). MP4 needs no
# package: imageio-ffmpeg's wheel carries its own ffmpeg.
#
# Grading: bubblewrap (bwrap), the sandbox that `python -m workbench.grading
# grade` runs every student submission in (its own user, no network, a
# throwaway directory, read-only everything else; see
# lessons/assignments/README.md). The grader refuses to run without it, and
# tests/test_assignments.py grades, so it is always installed.
#
# Browser tests: Chromium at /usr/bin/chromium and fonts, so that JupyterLab,
# the widgets and the figures render readable text in the screenshots (a bare
# Chromium without recommends has no fonts of its own). Never a browser of
# Playwright's own (`playwright install` downloads one; the tests drive
# Debian's Chromium).
#
# Idempotent: installs only what is missing, running `apt-get update` first
# only then. As root, or with sudo.
set -euo pipefail

usage() { echo "usage: bash scripts/install-system.sh [--browser]" >&2; }

browser=false
for arg in "$@"; do
    case "$arg" in
        --browser) browser=true ;;
        -h | --help) usage; exit 0 ;;
        *) echo "install-system.sh: unknown option $arg" >&2; usage; exit 2 ;;
    esac
done

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

wanted=(libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 bubblewrap)
if "$browser"; then
    wanted+=(fonts-dejavu-core fonts-liberation)
fi

command -v dpkg-query >/dev/null || { echo "install-system.sh: not a Debian system: install ${wanted[*]} (and chromium) with your package manager" >&2; exit 1; }

packages=()
for package in "${wanted[@]}"; do
    installed "$package" || packages+=("$package")
done
if "$browser" && [ ! -x /usr/bin/chromium ]; then
    packages+=(chromium)
fi

if [ "${#packages[@]}" -gt 0 ]; then
    sudo=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || { echo "install-system.sh: need root (or sudo) to install ${packages[*]}" >&2; exit 1; }
        sudo=(sudo)
    fi
    echo "install-system.sh: installing ${packages[*]}"
    export DEBIAN_FRONTEND=noninteractive
    "${sudo[@]}" apt-get update -q
    "${sudo[@]}" apt-get install -y -q --no-install-recommends "${packages[@]}"
else
    echo "install-system.sh: ${wanted[*]}$("$browser" && echo " chromium") already installed"
fi

if "$browser"; then
    # Debian's /usr/bin/chromium is a shell wrapper; its version line is the check.
    /usr/bin/chromium --version 2>/dev/null | head -n 1
fi
