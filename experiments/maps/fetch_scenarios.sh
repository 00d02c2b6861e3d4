#!/usr/bin/env bash
# Put the 25 random 10,000-agent scenarios of warehouse-20-40-10-2-2 (made for MAPF-LNS2, as
# redistributed with Kei18/lacam3, MIT: scripts/scen/scen-warehouse.zip) beside the first one
# in experiments/maps/, for experiments/field_warehouse.toml.  Never a dependency, never in CI.
#
#   experiments/maps/fetch_scenarios.sh LACAM3_DIR
#
# LACAM3_DIR: Kei18/lacam3, a work tree (`git clone https://github.com/Kei18/lacam3`) or a bare
#   git directory (the archive of its HEAD is read).  A scenario already here is compared with
#   the archive's and never written over; a difference stops the script (exit 1).
set -euo pipefail

if [[ $# -ne 1 ]]; then
    sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
HERE="$(cd "$(dirname "$0")" && pwd)"
SRC="$1"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT

if [[ "$(git -C "$SRC" rev-parse --is-bare-repository 2>/dev/null)" == "true" ]]; then
    git -C "$SRC" show HEAD:scripts/scen/scen-warehouse.zip > "$TMP/scen.zip"
    echo "lacam3 $(git -C "$SRC" rev-parse HEAD)"
else
    cp "$SRC/scripts/scen/scen-warehouse.zip" "$TMP/scen.zip"
fi
python3 - "$TMP/scen.zip" "$TMP/out" <<'PY'
import sys, zipfile
with zipfile.ZipFile(sys.argv[1]) as z:
    for name in z.namelist():
        base = name.rsplit("/", 1)[-1]
        if (name.startswith("scen-warehouse/") and base.endswith(".scen")
                and base.startswith("warehouse-20-40-10-2-2-10000agents-")):
            z.extract(name, sys.argv[2])
PY
added=0
for f in "$TMP"/out/scen-warehouse/*.scen; do
    dest="$HERE/$(basename "$f")"
    if [[ -e "$dest" ]]; then
        cmp -s "$f" "$dest" || { echo "$dest differs from the archive's; left as it is" >&2; exit 1; }
    else
        cp "$f" "$dest"
        added=$((added + 1))
    fi
done
echo "$added scenario files added; $(ls "$HERE"/warehouse-20-40-10-2-2-10000agents-*.scen | wc -l) in $HERE"
