#!/usr/bin/env bash
# Makes librealsense 2.56.5 available to `cargo build --features realsense` WITHOUT a system-wide
# librealsense install, for development and CI on machines with no camera (Debian bookworm has no
# librealsense package). A user with a real camera should install Intel's librealsense packages
# instead: see docs/realsense.md.
#
# How: the pyrealsense2 wheel on PyPI links librealsense statically into its Python extension
# module, which exports the whole rs2_* C API. This script
#   1. installs the few Debian packages that needs (only if missing, only with apt, only as root):
#      libusb-1.0-0, python3-venv, pkg-config, and the shared libpython the extension expects;
#   2. pip-installs pyrealsense2==2.56.5.9235 into a venv under PREFIX (nothing outside PREFIX);
#   3. copies the extension module to PREFIX/lib/librealsense2.so.2.56 (Intel's soname) and makes
#      the copy NEED the shared libpython (found beside it through a link and RUNPATH $ORIGIN);
#   4. writes PREFIX/lib/pkgconfig/realsense2.pc (what realsense-sys' build script asks pkg-config
#      for) and PREFIX/env.sh with the variables to export.
# The extension module leaves the CPython symbols of its Python binding undefined; the NEEDED
# libpython satisfies the loader (no Python code ever runs). No LD_PRELOAD is needed.
#
# Usage: scripts/realsense/setup.sh [PREFIX]
#   PREFIX defaults to $EXOGRASP_REALSENSE_PREFIX, else ~/.cache/exograsp/realsense-2.56.5.
#   Idempotent: a second run reuses the venv. Then: `source PREFIX/env.sh`.
set -euo pipefail

RS_VERSION=2.56.5
WHEEL_VERSION=2.56.5.9235
PREFIX="${1:-${EXOGRASP_REALSENSE_PREFIX:-${XDG_CACHE_HOME:-$HOME/.cache}/exograsp/realsense-$RS_VERSION}}"

log() { printf '[realsense setup] %s\n' "$*" >&2; }
die() { printf '[realsense setup] error: %s\n' "$*" >&2; exit 1; }

have_lib() { ldconfig -p 2>/dev/null | grep -q "[[:space:]]$1 "; }

# --- 1. Debian packages (only what is missing) ------------------------------------------------
PY="${PYTHON:-python3}"
command -v "$PY" >/dev/null 2>&1 || die "no $PY: install Debian's python3 (apt-get install python3)"
PYVER="$("$PY" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
case "$PYVER" in
    3.8 | 3.9 | 3.10 | 3.11 | 3.12) ;;
    *) die "pyrealsense2 $WHEEL_VERSION has wheels for CPython 3.8-3.12; $PY is $PYVER (set PYTHON=python3.11)" ;;
esac

# The shared libpython of that interpreter, as the extension module's undefined symbols need it.
find_libpython() {
    "$PY" - <<'EOF'
import os, sysconfig
names = [sysconfig.get_config_var(v) for v in ("INSTSONAME", "LDLIBRARY")]
names = [n for n in names if n and ".so" in n]
dirs = [sysconfig.get_config_var(v) for v in ("LIBDIR", "LIBPL")]
multiarch = sysconfig.get_config_var("MULTIARCH")
if multiarch:
    dirs.append(os.path.join("/usr/lib", multiarch))
for d in dirs:
    for n in names:
        p = os.path.join(d or "", n)
        if d and os.path.exists(p):
            print(os.path.realpath(p))
            raise SystemExit(0)
EOF
}

missing=()
have_lib libusb-1.0.so.0 || missing+=(libusb-1.0-0)
have_lib libudev.so.1 || missing+=(libudev1)
command -v pkg-config >/dev/null 2>&1 || missing+=(pkg-config)
"$PY" -c 'import venv, ensurepip' >/dev/null 2>&1 || missing+=("python$PYVER-venv")
[ -n "$(find_libpython)" ] || missing+=("libpython$PYVER")
if [ ${#missing[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        log "installing Debian packages: ${missing[*]}"
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" >&2 ||
            { apt-get update >&2 && DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}" >&2; }
    else
        die "missing Debian packages: ${missing[*]} (run: sudo apt-get install ${missing[*]})"
    fi
fi
LIBPYTHON="$(find_libpython)"
[ -n "$LIBPYTHON" ] || die "no shared libpython$PYVER found for $PY"

# --- 2. the wheel, in a venv under PREFIX ------------------------------------------------------
mkdir -p "$PREFIX"
if [ ! -x "$PREFIX/venv/bin/python" ]; then
    log "creating venv $PREFIX/venv ($PY $PYVER)"
    "$PY" -m venv "$PREFIX/venv"
fi
if ! "$PREFIX/venv/bin/python" -m pip show pyrealsense2 2>/dev/null | grep -qx "Version: $WHEEL_VERSION"; then
    log "pip install pyrealsense2==$WHEEL_VERSION"
    "$PREFIX/venv/bin/python" -m pip install --disable-pip-version-check --quiet "pyrealsense2==$WHEEL_VERSION" >&2
fi
EXT="$(ls "$PREFIX"/venv/lib/python*/site-packages/pyrealsense2/pyrealsense2.cpython-*.so 2>/dev/null | head -n 1)"
[ -n "$EXT" ] || die "pyrealsense2's extension module not found under $PREFIX/venv"

# --- 3. the library --------------------------------------------------------------------------
# A copy of the extension module, renamed to Intel's soname (librealsense2.so.2.56, so binaries
# built here run against Intel's packages too) and made to NEED the shared libpython that
# provides the CPython symbols its (unused) Python binding refers to: rustc links with
# --as-needed, so listing libpython in the .pc would be dropped, and LD_PRELOAD is fragile.
LIBDIR="$PREFIX/lib"
SONAME="librealsense2.so.${RS_VERSION%.*}"
PYLIB="$(basename "$LIBPYTHON")"
mkdir -p "$LIBDIR/pkgconfig"
if [ ! -x "$PREFIX/venv/bin/patchelf" ]; then
    log "pip install patchelf (to edit the copy's soname and NEEDED entries)"
    "$PREFIX/venv/bin/python" -m pip install --disable-pip-version-check --quiet "patchelf==0.17.2.2" >&2
fi
PATCHELF="$PREFIX/venv/bin/patchelf"
cp -f "$EXT" "$LIBDIR/$SONAME.tmp"
"$PATCHELF" --set-soname "$SONAME" "$LIBDIR/$SONAME.tmp"
"$PATCHELF" --add-needed "$PYLIB" "$LIBDIR/$SONAME.tmp"
"$PATCHELF" --set-rpath '$ORIGIN' "$LIBDIR/$SONAME.tmp"
mv -f "$LIBDIR/$SONAME.tmp" "$LIBDIR/$SONAME"
ln -sfn "$SONAME" "$LIBDIR/librealsense2.so"
ln -sfn "$LIBPYTHON" "$LIBDIR/$PYLIB"
# A stale link from an older layout of this script would shadow nothing, but is confusing.
rm -f "$LIBDIR"/pyrealsense2.cpython-*.so.* "$LIBDIR/libpython$PYVER.so"

# --- 4. pkg-config file and env ----------------------------------------------------------------
cat >"$LIBDIR/pkgconfig/realsense2.pc" <<EOF
# Written by exograsp scripts/realsense/setup.sh: librealsense $RS_VERSION from the
# pyrealsense2 $WHEEL_VERSION wheel (development / CI only; not Intel's packaging).
prefix=$PREFIX
libdir=\${prefix}/lib

Name: realsense2
Description: Intel(R) RealSense(tm) Cross Platform API ($RS_VERSION, from pyrealsense2 $WHEEL_VERSION)
Version: $RS_VERSION
Libs: -L\${libdir} -lrealsense2
Cflags:
EOF

cat >"$PREFIX/env.sh" <<EOF
# source this file before building or running exograsp with --features realsense
export PKG_CONFIG_PATH="$LIBDIR/pkgconfig\${PKG_CONFIG_PATH:+:\$PKG_CONFIG_PATH}"
export LD_LIBRARY_PATH="$LIBDIR\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
EOF

log "librealsense $RS_VERSION ready in $PREFIX"
log "export these (or: source $PREFIX/env.sh):"
cat <<EOF
export PKG_CONFIG_PATH="$LIBDIR/pkgconfig\${PKG_CONFIG_PATH:+:\$PKG_CONFIG_PATH}"
export LD_LIBRARY_PATH="$LIBDIR\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
EOF
