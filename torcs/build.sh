#!/usr/bin/env bash
# Builds the project's SCR robot for Debian's stock TORCS 1.3.7 and lays out a
# private TORCS library folder, changing nothing under /usr:
#   .cache/torcs/lib/drivers/scr/scr.so   this robot
#   .cache/torcs/lib/{modules,lib}        symlinks to the stock ones
#   .cache/torcs/lib/drivers/NAME         symlinks to the stock robots
# Installs what it needs with apt-get when missing: torcs, g++, the plib
# headers, and TORCS's headers from the source package (a deb-src entry for
# bookworm, `apt-get source torcs` into .cache/torcs/src; never committed).
# Idempotent; quick when everything is there.
set -euo pipefail
cd "$(dirname "$0")/.."
CACHE="$PWD/.cache/torcs"
mkdir -p "$CACHE"

apt_install() {
  [ "$(id -u)" = 0 ] || { echo "torcs/build.sh: need root for apt-get install $*" >&2; exit 1; }
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}

[ -x /usr/games/torcs ] || apt_install torcs
command -v g++ >/dev/null || apt_install g++
[ -f /usr/include/plib/sg.h ] || apt_install libplib-dev

# TORCS's headers: only in the source package.
SRC="$(ls -d "$CACHE"/src/torcs-1.3.7*/ 2>/dev/null | head -n 1 || true)"
if [ -z "$SRC" ]; then
  command -v dpkg-source >/dev/null || apt_install dpkg-dev
  if ! apt-get source --print-uris torcs >/dev/null 2>&1; then
    cat > /etc/apt/sources.list.d/opgd-torcs-src.sources <<SOURCES
Types: deb-src
URIs: http://deb.debian.org/debian
Suites: bookworm
Components: main
Signed-By: /usr/share/keyrings/debian-archive-keyring.gpg
SOURCES
    apt-get update -qq
  fi
  mkdir -p "$CACHE/src"
  (cd "$CACHE/src" && apt-get source -qq torcs >/dev/null 2>&1)
  SRC="$(ls -d "$CACHE"/src/torcs-1.3.7*/ | head -n 1)"
fi
SRC="${SRC%/}/src"

# The include folder TORCS's own build would export.
INC="$CACHE/include"
mkdir -p "$INC/tmath"
for h in "$SRC"/interfaces/*.h "$SRC/libs/tgf/tgf.h" "$SRC/linux/osspec.h" "$SRC/libs/robottools/robottools.h"; do
  ln -sf "$h" "$INC/"
done
for h in "$SRC"/libs/math/*.h; do ln -sf "$h" "$INC/tmath/"; done

STOCK="$(sed -n 's/^LIBDIR=\${prefix}/\/usr/p' /usr/games/torcs)"
[ -d "$STOCK/drivers" ] || { echo "torcs/build.sh: stock TORCS libdir not found ($STOCK)" >&2; exit 1; }
LIB="$CACHE/lib"
mkdir -p "$LIB/drivers/scr"
ln -sfn "$STOCK/modules" "$LIB/modules"
ln -sfn "$STOCK/lib" "$LIB/lib"
for d in "$STOCK"/drivers/*; do ln -sfn "$d" "$LIB/drivers/$(basename "$d")"; done

SO="$LIB/drivers/scr/scr.so"
if [ ! -f "$SO" ] || [ torcs/scr/scr.cpp -nt "$SO" ]; then
  g++ -std=c++17 -O2 -Wall -Wextra -fPIC -shared -o "$SO" torcs/scr/scr.cpp \
    -isystem "$INC" -L"$STOCK/lib" -lrobottools -ltgf -Wl,-rpath,"$STOCK/lib"
  echo "built $SO"
fi
echo "$LIB" > "$CACHE/libdir"
