#!/usr/bin/env bash
# SPDX-License-Identifier: MIT OR Apache-2.0
#
# Python tools for the device-tree and Buildroot checks, in a venv of their own at
# ${UVDAR_LAB:-<repo>/.lab}/venv-tools (never the system Python):
#   dtschema    dt-doc-validate (binding YAML) and dt-validate (built blob against the binding)
#   kconfiglib  parses buildroot/Config.in and the package Config.in files (scripts/test.d/55)
# Versions are pinned so a check that passes today does not start failing because PyPI moved.
# Idempotent: a stamp holding the requirement list skips the pip run when nothing changed.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
lab=${UVDAR_LAB:-$repo/.lab}
venv=$lab/venv-tools
reqs=(dtschema==2026.9 kconfiglib==14.1.0)

if [[ -x $venv/bin/dt-validate && -f $venv/.stamp && $(cat "$venv/.stamp") == "${reqs[*]}" ]]; then
	echo "35-dtschema: ${reqs[*]} already in $venv"
	exit 0
fi
if [[ ! -x $venv/bin/python3 ]]; then
	python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --disable-pip-version-check "${reqs[@]}"
# Prove the entry points run before recording success.
"$venv/bin/dt-doc-validate" --version >/dev/null
"$venv/bin/python3" -c 'import kconfiglib'
echo "${reqs[*]}" >"$venv/.stamp"
echo "35-dtschema: ${reqs[*]} installed in $venv"
