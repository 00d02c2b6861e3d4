#!/usr/bin/env bash
# Build Kei18/tswap's `app` (TSWAP, FlowNetwork) from a source snapshot, for
# experiments/bench_peers.py.  Never a dependency of jaxmrta, never run in CI.
#
#   experiments/peers/build_tswap.sh SNAPSHOT_DIR [GRID_PATHFINDING_DIR] [BUILD_DIR]
#
# SNAPSHOT_DIR: Kei18/tswap, either a work tree (a user: `git clone --recursive
#   https://github.com/Kei18/tswap.git`, which also fills third_party/grid-pathfinding) or a
#   bare git directory (app.cpp and unlabeled_mapf/ of its HEAD are exported).
# GRID_PATHFINDING_DIR: Kei18/grid-pathfinding, a work tree or a bare git directory; default:
#   SNAPSHOT_DIR/third_party/grid-pathfinding.  From a bare directory the commit that tswap's
#   gitlink pins (`git rev-parse HEAD:third_party/grid-pathfinding`) is exported; a work tree
#   at another commit is used with a warning.
# BUILD_DIR: default experiments/peers/build (git-ignored).  The binary is BUILD_DIR/tswap-app.
#
# The build compiles app.cpp, unlabeled_mapf/src/*.cpp and grid-pathfinding's graph/src/*.cpp
# with g++ -O3 -march=native -std=c++17 (upstream's CMake flags), without CMake, so neither
# googletest nor any source file is needed or changed.  Two differences from upstream's build,
# both flags:
#   -include cstring  grid-pathfinding's graph.cpp calls std::memset without <cstring>, which
#                     recent libstdc++ no longer includes through other headers;
#   no -D_MAPDIR_     upstream reads `map_file=` relative to tswap's map/ folder; this build
#                     reads it as given (an absolute path, or relative to the working dir).
set -euo pipefail

if [[ $# -lt 1 || $# -gt 3 ]]; then
    sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
fi
HERE="$(cd "$(dirname "$0")" && pwd)"
SNAP="$(cd "$1" && pwd)"
BUILD="${3:-$HERE/build}"
mkdir -p "$BUILD"
BUILD="$(cd "$BUILD" && pwd)"

is_bare() { [[ "$(git -C "$1" rev-parse --is-bare-repository 2>/dev/null)" == "true" ]]; }

# --- tswap
if is_bare "$SNAP"; then
    TSWAP_REV="$(git -C "$SNAP" rev-parse HEAD)"
    PINNED="$(git -C "$SNAP" rev-parse HEAD:third_party/grid-pathfinding)"
    rm -rf "$BUILD/tswap-src" && mkdir -p "$BUILD/tswap-src"
    # (git names blobs missing from a partial snapshot, e.g. instances.zip; those are not needed)
    git -C "$SNAP" archive HEAD app.cpp unlabeled_mapf 2>/dev/null | tar -x -C "$BUILD/tswap-src"
    TSWAP="$BUILD/tswap-src"
else
    TSWAP="$SNAP"
    TSWAP_REV="$(git -C "$SNAP" rev-parse HEAD 2>/dev/null || echo unknown)"
    PINNED="$(git -C "$SNAP" rev-parse HEAD:third_party/grid-pathfinding 2>/dev/null || true)"
fi
[[ -f "$TSWAP/app.cpp" && -d "$TSWAP/unlabeled_mapf/src" ]] \
    || { echo "build_tswap: $1 is not a Kei18/tswap snapshot (no app.cpp, unlabeled_mapf/src)" >&2; exit 2; }

# --- grid-pathfinding at the pinned commit
GP_ARG="${2:-}"
GP_ARG="${GP_ARG:-$TSWAP/third_party/grid-pathfinding}"
[[ -d "$GP_ARG" ]] || { echo "build_tswap: no grid-pathfinding at $GP_ARG (clone tswap with --recursive, or give its path)" >&2; exit 2; }
GP_ARG="$(cd "$GP_ARG" && pwd)"
if is_bare "$GP_ARG"; then
    REV="${PINNED:-HEAD}"
    git -C "$GP_ARG" cat-file -e "$REV^{commit}" 2>/dev/null \
        || { echo "build_tswap: $GP_ARG lacks the pinned commit $REV" >&2; exit 2; }
    GP_REV="$(git -C "$GP_ARG" rev-parse "$REV")"
    rm -rf "$BUILD/grid-pathfinding-src" && mkdir -p "$BUILD/grid-pathfinding-src"
    git -C "$GP_ARG" archive "$GP_REV" graph | tar -x -C "$BUILD/grid-pathfinding-src"
    GP="$BUILD/grid-pathfinding-src"
else
    GP="$GP_ARG"
    GP_REV="$(git -C "$GP" rev-parse HEAD 2>/dev/null || echo unknown)"
fi
[[ -d "$GP/graph/src" ]] \
    || { echo "build_tswap: $GP is not a Kei18/grid-pathfinding snapshot (no graph/src; an empty submodule?)" >&2; exit 2; }
if [[ -n "$PINNED" && "$GP_REV" != "$PINNED" ]]; then
    echo "build_tswap: warning: grid-pathfinding at $GP_REV, tswap pins $PINNED" >&2
fi

# --- compile
g++ -O3 -march=native -std=c++17 -include cstring \
    -I "$TSWAP/unlabeled_mapf/include" -I "$GP/graph/include" \
    "$TSWAP/app.cpp" "$TSWAP"/unlabeled_mapf/src/*.cpp "$GP"/graph/src/*.cpp \
    -o "$BUILD/tswap-app"
printf 'tswap %s\ngrid-pathfinding %s (pinned %s)\n' "$TSWAP_REV" "$GP_REV" "${PINNED:-?}" \
    > "$BUILD/tswap-app.version"
echo "$BUILD/tswap-app"
cat "$BUILD/tswap-app.version"
