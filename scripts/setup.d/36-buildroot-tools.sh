#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Python modules Buildroot's utils/check-package needs (scripts/test.d/55 runs it on the
# external tree), in the tools venv ${UVDAR_LAB:-<repo>/.lab}/venv-tools made by 35-dtschema.sh:
#   python-magic  file type detection (Debian's libmagic1 underneath)
#   flake8        its check of Python files (buildroot/utils/check-external.py)
# Pinned; a stamp of its own skips the pip run when nothing changed.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
lab=${UVDAR_LAB:-$repo/.lab}
venv=$lab/venv-tools
reqs=(python-magic==0.4.27 flake8==7.5.0)
stamp=$venv/.stamp-buildroot-tools

if [[ -f $stamp && $(cat "$stamp") == "${reqs[*]}" ]]; then
	echo "36-buildroot-tools: ${reqs[*]} already in $venv"
	exit 0
fi
if [[ ! -x $venv/bin/python3 ]]; then
	python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "${reqs[@]}"
"$venv/bin/python3" -c 'import magic, flake8.main.application; magic.from_file("/bin/sh")'
echo "${reqs[*]}" >"$stamp"
echo "36-buildroot-tools: ${reqs[*]} installed in $venv"
