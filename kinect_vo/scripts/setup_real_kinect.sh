#!/usr/bin/env bash
# Makes a real Kinect v1 usable by kinect_vo/KinectDriver on Debian 12, in one command (as root or a sudoer):
#
#   kinect_vo/scripts/setup_real_kinect.sh [--workdir DIR] [--dest DIR] [--no-udev] [--keep]
#
# Debian's OpenNI2 has no Kinect v1 plugin. This builds the OpenNI2 driver of Debian's own libfreenect source
# package (-DBUILD_OPENNI2_DRIVER=ON) and installs it as libFreenectDriver.so.0 in the folder Debian's libOpenNI2
# loads plugins from (<dir of libOpenNI2.so.0>/OpenNI2/Drivers/), then installs the udev rule for the Kinect
# (launch/udev/51-kinect.rules: the camera, motor and audio devices usable without root).
# Steps: deb-src entries for apt (added, in a file of their own, only if none are configured), apt-get update,
# build dependencies (apt-get build-dep libfreenect), apt-get source libfreenect, cmake + make, install, udev.
#   --workdir DIR  build there (default: a temporary folder, removed afterwards unless --keep)
#   --dest DIR     install the plugin into DIR instead of OpenNI2's Drivers folder (for a dry run)
#   --no-udev      skip the udev rule
# Afterwards, plug the Kinect in (replug it if it was in) and check with:
#   roslaunch kinect_vo_bringup kinect_driver.launch      (logs "opened ... Kinect ..." and streams when subscribed)
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
RULE="$HERE/../../launch/udev/51-kinect.rules"
WORKDIR=""
DEST=""
UDEV=1
KEEP=0
while [ $# -gt 0 ]; do
  case "$1" in
    --workdir) WORKDIR="$2"; shift 2 ;;
    --dest) DEST="$2"; shift 2 ;;
    --no-udev) UDEV=0; shift ;;
    --keep) KEEP=1; shift ;;
    -h|--help) sed -n '2,20p' "$0"; exit 0 ;;
    *) echo "unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

say() { echo "[setup_real_kinect] $*"; }
as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }
export DEBIAN_FRONTEND=noninteractive

# 1. deb-src entries: apt-get source needs them. Mirror the configured deb entries (deb822 .sources files and
#    one-line .list entries) as deb-src in kinect-vo-deb-src.{sources,list}, leaving the originals untouched.
has_deb_src() {
  grep -hqsE '^[[:space:]]*deb-src[[:space:]]' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null && return 0
  grep -hqsE '^Types:.*\bdeb-src\b' /etc/apt/sources.list.d/*.sources 2>/dev/null && return 0
  return 1
}
if has_deb_src; then
  say "deb-src entries present"
else
  say "adding deb-src entries (a copy of the deb entries)"
  tmp_sources="$(mktemp)"
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    # Keep each stanza (paragraph) whose Types has deb, with deb-src as its only type.
    awk 'BEGIN { RS = ""; ORS = "\n\n" }
      { n = split($0, lines, "\n"); out = ""; keep = 0
        for (i = 1; i <= n; i++) {
          if (lines[i] ~ /^Types:/) { if (lines[i] ~ /[ \t]deb([ \t]|$)/) keep = 1; lines[i] = "Types: deb-src" }
          out = out (i > 1 ? "\n" : "") lines[i]
        }
        if (keep) print out }' "$f" >> "$tmp_sources"
  done
  if [ -s "$tmp_sources" ]; then
    as_root install -m 0644 "$tmp_sources" /etc/apt/sources.list.d/kinect-vo-deb-src.sources
  fi
  tmp_list="$(mktemp)"
  grep -hsE '^[[:space:]]*deb[[:space:]]' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
    sed -E 's/^[[:space:]]*deb[[:space:]]/deb-src /' > "$tmp_list" || true
  if [ -s "$tmp_list" ]; then
    as_root install -m 0644 "$tmp_list" /etc/apt/sources.list.d/kinect-vo-deb-src.list
  fi
  rm -f "$tmp_sources" "$tmp_list"
  has_deb_src || { say "found no deb entries to mirror as deb-src: add deb-src lines for Debian 12 by hand"; exit 1; }
fi

# 2. Build dependencies and the source.
say "apt-get update, build dependencies of libfreenect, libopenni2-dev"
as_root apt-get update -qq
as_root apt-get install -y -qq --no-install-recommends dpkg-dev build-essential cmake pkg-config libopenni2-dev \
  libusb-1.0-0-dev
as_root apt-get build-dep -y -qq libfreenect

CLEAN=0
if [ -z "$WORKDIR" ]; then
  WORKDIR="$(mktemp -d)"
  [ "$KEEP" -eq 1 ] || CLEAN=1
fi
mkdir -p "$WORKDIR"
cleanup() { if [ "$CLEAN" -eq 1 ]; then rm -rf "$WORKDIR"; fi; }
trap cleanup EXIT
cd "$WORKDIR"
say "fetching Debian's libfreenect source into $WORKDIR"
if ! apt-get source -qq libfreenect; then
  # The Debian packaging part can be missing on a partial mirror; the driver needs only the upstream source.
  orig="$(find "$WORKDIR" -maxdepth 1 -name 'libfreenect_*.orig.tar.*' | head -n 1)"
  [ -n "$orig" ] || { say "apt-get source libfreenect failed"; exit 1; }
  say "apt-get source did not fetch everything: building from $(basename "$orig") without Debian's patches"
  tar -xf "$orig" -C "$WORKDIR"
fi
SRC="$(find "$WORKDIR" -mindepth 1 -maxdepth 1 -type d -name 'libfreenect-*' | head -n 1)"
[ -n "$SRC" ] && [ -d "$SRC/OpenNI2-FreenectDriver" ] || { say "no OpenNI2-FreenectDriver in the libfreenect source"; exit 1; }

# 3. Only the OpenNI2 driver (and the libfreenect it links statically), against Debian's OpenNI2 headers (first
#    on the include path, before the copy bundled in the source). -fpermissive: libfreenect 0.5.3's driver
#    initialises static const float members in its class, which GCC 12 otherwise rejects.
say "building the OpenNI2 driver (-DBUILD_OPENNI2_DRIVER=ON)"
cmake -S "$SRC" -B "$WORKDIR/build" -DCMAKE_BUILD_TYPE=Release -DBUILD_OPENNI2_DRIVER=ON \
  -DBUILD_EXAMPLES=OFF -DBUILD_FAKENECT=OFF -DBUILD_C_SYNC=OFF -DBUILD_CPP=OFF -DBUILD_PYTHON=OFF \
  -DBUILD_PYTHON2=OFF -DBUILD_PYTHON3=OFF -DBUILD_CV=OFF -DBUILD_AS3_SERVER=OFF -DBUILD_REDIST_PACKAGE=ON \
  -DCMAKE_CXX_FLAGS="-I/usr/include/openni2 -fpermissive" > "$WORKDIR/cmake.log" 2>&1
make -C "$WORKDIR/build" -j"$(nproc)" FreenectDriver > "$WORKDIR/make.log" 2>&1 ||
  { tail -n 30 "$WORKDIR/make.log"; say "build failed (full log: $WORKDIR/make.log)"; CLEAN=0; exit 1; }
PLUGIN="$(find "$WORKDIR/build" -name 'libFreenectDriver.so*' -type f | head -n 1)"
[ -n "$PLUGIN" ] || { say "the build made no libFreenectDriver.so"; exit 1; }
nm -D --defined-only "$PLUGIN" | grep -q oniDriverCreate || { say "$PLUGIN is not an OpenNI2 driver"; exit 1; }

# 4. Install where Debian's libOpenNI2 looks: <dir of libOpenNI2.so.0>/OpenNI2/Drivers, as lib*.so.0.
if [ -z "$DEST" ]; then
  OPENNI2_LIB="$(/sbin/ldconfig -p | awk '/libOpenNI2\.so\.0 / { print $NF; exit }')"
  [ -n "$OPENNI2_LIB" ] || { say "libOpenNI2.so.0 not found (apt-get install libopenni2-0)"; exit 1; }
  DEST="$(dirname "$(readlink -f "$OPENNI2_LIB")")/OpenNI2/Drivers"
fi
as_root install -d "$DEST"
as_root install -m 0644 "$PLUGIN" "$DEST/libFreenectDriver.so.0"
say "installed $DEST/libFreenectDriver.so.0"

# 5. udev rule: the Kinect's USB devices usable without root.
if [ "$UDEV" -eq 1 ]; then
  as_root install -m 0644 "$RULE" /etc/udev/rules.d/51-kinect.rules
  if command -v udevadm > /dev/null && [ -d /run/udev ]; then
    as_root udevadm control --reload-rules && as_root udevadm trigger --subsystem-match=usb || true
  fi
  say "installed /etc/udev/rules.d/51-kinect.rules (replug the Kinect)"
fi
say "done: plug the Kinect in and run roslaunch kinect_vo_bringup kinect_driver.launch"
