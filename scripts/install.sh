#!/usr/bin/env bash
# Installs the glints C library: header, shared and static library, pkg-config file and
# CMake package, under a prefix.
#
#   cargo build --release
#   scripts/install.sh --prefix /usr/local [--lib-dir DIR]
#
# --lib-dir: where libglints.so and libglints.a were built (default:
# ${CARGO_TARGET_DIR:-target}/release). Afterwards a host compiles with
#   cc app.c $(pkg-config --cflags --libs glints)
# (PKG_CONFIG_PATH=PREFIX/lib/pkgconfig for a non-standard prefix), or uses
# find_package(glints) in CMake (CMAKE_PREFIX_PATH=PREFIX).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
prefix=""
lib_dir="${CARGO_TARGET_DIR:-$root/target}/release"
while (($#)); do
  case "$1" in
    --prefix) prefix="$2"; shift 2 ;;
    --lib-dir) lib_dir="$2"; shift 2 ;;
    *) echo "install.sh: unknown argument '$1' (--prefix DIR, --lib-dir DIR)" >&2; exit 2 ;;
  esac
done
[ -n "$prefix" ] || { echo "install.sh: --prefix DIR is required" >&2; exit 2; }
for f in libglints.so libglints.a; do
  [ -f "$lib_dir/$f" ] || { echo "install.sh: $lib_dir/$f not found (run cargo build --release, or pass --lib-dir)" >&2; exit 1; }
done
header="$root/include/glints.h"
version_of() { sed -n "s/^#define GLINTS_VERSION_$1 \([0-9]*\)$/\1/p" "$header"; }
major="$(version_of MAJOR)"; minor="$(version_of MINOR)"; patch="$(version_of PATCH)"
version="$major.$minor.$patch"

# The static library's own dependencies (Embree as build.rs picks it: 4 before 3).
embree=embree3
for dir in ${EMBREE_INCLUDE_DIR:-} /usr/include /usr/local/include; do
  if [ -f "$dir/embree4/rtcore.h" ]; then embree=embree4; break; fi
  if [ -f "$dir/embree3/rtcore.h" ]; then break; fi
done
private_libs=("$embree" gcc_s util rt pthread m dl c)
libs_private="$(printf -- '-l%s ' "${private_libs[@]}")"
cmake_private="$(IFS=';'; echo "${private_libs[*]}")"

mkdir -p "$prefix/include" "$prefix/lib/pkgconfig" "$prefix/lib/cmake/glints"
prefix="$(cd "$prefix" && pwd)"
install -m 644 "$header" "$prefix/include/glints.h"
# Copy to a temporary name, then rename, so a running host never sees a half-written file.
for f in libglints.so libglints.a; do
  install -m 755 "$lib_dir/$f" "$prefix/lib/.$f.tmp"
  mv -f "$prefix/lib/.$f.tmp" "$prefix/lib/$f"
done
chmod 644 "$prefix/lib/libglints.a"
subst() {
  sed -e "s|@PREFIX@|$prefix|g" -e "s|@VERSION@|$version|g" -e "s|@VERSION_MAJOR@|$major|g" \
      -e "s|@VERSION_MINOR@|$minor|g" -e "s|@LIBS_PRIVATE@|${libs_private% }|g" \
      -e "s|@CMAKE_LIBS_PRIVATE@|$cmake_private|g" "$1" > "$2.tmp"
  mv -f "$2.tmp" "$2"
}
subst "$root/packaging/glints.pc.in" "$prefix/lib/pkgconfig/glints.pc"
subst "$root/packaging/glintsConfig.cmake.in" "$prefix/lib/cmake/glints/glintsConfig.cmake"
subst "$root/packaging/glintsConfigVersion.cmake.in" "$prefix/lib/cmake/glints/glintsConfigVersion.cmake"
echo "installed glints $version to $prefix"
