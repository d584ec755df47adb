#!/usr/bin/env bash
# One set-up path for the README, the tests and CI. Idempotent: each step checks a stamp and
# does nothing (and prints nothing) when its inputs have not changed.
#   build/venv         Python venv over Debian's ROS (pinned: requirements.txt)
#   build/models       the MediaPipe HandLandmarker bundles (full and lite landmarks), built from the mediapipe 0.10.21 wheel
#   build/share        a package.xml shim so rviz finds the Panda meshes (PLATFORM.md)
#   build/rosdep       the rosdep database catkin_lint checks package.xml against (offline)
#   build/src,devel    the catkin workspace holding this repository (and vendor/ where needed)
#   build/env.sh       the one file to source
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
WS="$ROOT/build"
VENV="$WS/venv"
STAMPS="$WS/stamps"
mkdir -p "$STAMPS"
# catkin and catkin_lint must not look into the venv and the build folders
touch "$WS/CATKIN_IGNORE"
say() { printf 'setup: %s\n' "$*"; }
LOG="$WS/setup.log"
# Run a noisy step quietly; show its output only when it fails.
quiet() { "$@" >"$LOG" 2>&1 || { tail -n 40 "$LOG"; say "failed: $*"; exit 1; }; }
stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
digest() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }

# 1. Debian packages
mapfile -t PKGS < <(grep -v '^\s*#' "$ROOT/deps/debian.txt" | sed '/^\s*$/d')
missing=$(dpkg-query -W -f='${Status} ${Package}\n' "${PKGS[@]}" 2>/dev/null | awk '$3 == "installed" {print $4}' \
  | sort | comm -13 - <(printf '%s\n' "${PKGS[@]}" | sort) || true)
if [ -n "$missing" ]; then
  say "installing Debian packages: $(echo $missing)"
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
  quiet $SUDO apt-get update -qq
  quiet $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing
fi

# 2. The venv (Debian's python so rospy is visible; pip's numpy/open3d/pin/ompl on top)
req=$(digest "$ROOT/requirements.txt")
if [ ! -x "$VENV/bin/python3" ] || ! stamp_ok venv "$req"; then
  say "creating the Python venv (pinned requirements, about a minute)"
  [ -x "$VENV/bin/python3" ] || /usr/bin/python3 -m venv --system-site-packages "$VENV"
  quiet "$VENV/bin/pip" install -q --disable-pip-version-check -r "$ROOT/requirements.txt"
  echo "$req" > "$STAMPS/venv"
fi

# 3. The MediaPipe hand bundles (the current mediapipe wheel ships no models)
bundles="$WS/models/hand_landmarker.task;$WS/models/hand_landmarker_lite.task"
if [ ! -f "${bundles%;*}" ] || [ ! -f "${bundles#*;}" ]; then
  say "building the MediaPipe hand bundles from the mediapipe 0.10.21 wheel"
  mkdir -p "$WS/cache" "$WS/models"
  quiet "$VENV/bin/pip" download -q --disable-pip-version-check --no-deps -d "$WS/cache" mediapipe==0.10.21
  "$VENV/bin/python3" "$ROOT/scripts/make_hand_bundle.py" "$WS"/cache/mediapipe-0.10.21-*.whl "$WS/models"
fi

# 4. The Panda meshes under the package name the URDF uses (package://example-robot-data/...)
erd="$WS/share/example-robot-data"
if [ ! -f "$erd/package.xml" ] || [ ! -e "$erd/robots" ]; then
  robots=$(ls -d "$VENV"/lib/python3*/site-packages/cmeel.prefix/share/example-robot-data/robots)
  mkdir -p "$erd"
  ln -sfn "$robots" "$erd/robots"
  cat > "$erd/package.xml" <<'XML'
<?xml version="1.0"?>
<package format="3">
  <name>example-robot-data</name>
  <version>6.0.0</version>
  <description>Name shim for the Panda meshes of the example-robot-data wheel (made by scripts/setup.sh).</description>
  <maintainer email="handover@example.org">handover developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
XML
fi

# 5. The rosdep database, made offline: Debian's packaged rules (ROS packages) and
# deps/rosdep.yaml (the Python keys, upstream's names), as file:// sources, with an empty rosdistro
# index so that `rosdep update` downloads nothing. catkin_lint reads build/rosdep/rosdep.
RD="$WS/rosdep"
rules=$(digest /usr/share/python3-rosdep2/debian.yaml "$ROOT/deps/rosdep.yaml")
if [ ! -d "$RD/rosdep/sources.cache" ] || ! stamp_ok rosdep "$rules"; then
  say "loading the rosdep rules (offline)"
  mkdir -p "$RD/sources.list.d"
  printf 'yaml file://%s debian\n' /usr/share/python3-rosdep2/debian.yaml "$ROOT/deps/rosdep.yaml" > "$RD/sources.list.d/10-handover.list"
  printf 'type: index\nversion: 4\ndistributions: {}\n' > "$RD/index.yaml"
  quiet env ROSDEP_SOURCE_PATH="$RD/sources.list.d" ROSDISTRO_INDEX_URL="file://$RD/index.yaml" ROS_HOME="$RD" rosdep update
  echo "$rules" > "$STAMPS/rosdep"
fi

# 6. The catkin workspace (rebuilt when what catkin reads changes)
vendored=$(bash "$ROOT/scripts/source_space.sh" "$WS/src")
build=$(cd "$ROOT" && { echo "$vendored"; ls nodes test/graph 2>/dev/null; cat scripts/source_space.sh CMakeLists.txt package.xml setup.py cfg/* config/handover.yaml msg/*.msg vendor/*/CMakeLists.txt vendor/*/package.xml vendor/*/msg/* vendor/*/action/*; } | sha256sum | cut -c1-16)
if [ ! -f "$WS/devel/setup.bash" ] || ! stamp_ok catkin "$build"; then
  say "building the catkin workspace"
  quiet catkin_make -C "$WS" -DPYTHON_EXECUTABLE="$VENV/bin/python3" -DCATKIN_ENABLE_TESTING=ON \
    -Dhandover_HAND_BUNDLES="$bundles" -Dhandover_PANDA_SHIM="$erd"
  echo "$build" > "$STAMPS/catkin"
fi

# 7. The file to source
envsh="$WS/env.sh"
new=$(cat <<SH
# Made by scripts/setup.sh: gives this shell 'roslaunch handover ...' with the venv's Python.
# The ROS network settings of the calling shell are kept (two machines on one master: set
# ROS_MASTER_URI and ROS_IP before sourcing). With neither ROS_HOSTNAME nor ROS_IP set and the
# master on this machine (or none named), nodes advertise localhost: this machine's own
# hostname may not resolve.
case "\${ROS_MASTER_URI:-http://localhost:11311}" in
  http://localhost:* | http://127.0.0.1:*) local_master=1 ;;
  *) local_master=0 ;;
esac
if [ -z "\${ROS_HOSTNAME:-}\${ROS_IP:-}" ]; then
  if [ "\$local_master" = 1 ]; then
    export ROS_HOSTNAME=localhost
  else
    echo "env.sh: ROS_MASTER_URI=\$ROS_MASTER_URI is another machine: set ROS_IP to this machine's address" >&2
  fi
fi
unset local_master
export ROS_MASTER_URI=\${ROS_MASTER_URI:-http://localhost:11311}
source "$WS/devel/setup.bash"
export PATH="$VENV/bin:\$PATH"
export ROS_PACKAGE_PATH="$WS/share:\$ROS_PACKAGE_PATH"
SH
)
[ -f "$envsh" ] && [ "$(cat "$envsh")" = "$new" ] || { printf '%s\n' "$new" > "$envsh"; say "wrote $envsh"; }
