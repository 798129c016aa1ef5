#!/usr/bin/env bash
# One entry point for a fresh Debian 12 / Ubuntu 22.04+ machine (as root or with sudo):
#   bash scripts/setup.sh demo   install everything, build, run `legofn demo`
#   bash scripts/setup.sh test   install everything, build, run the whole test suite
#   bash scripts/setup.sh build  install everything and build only
#   bash scripts/setup.sh ros    also install ROS 1 (Debian's packages) for `legofn ros`
# Each step is skipped when it has nothing to do, so a second run does not rebuild.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
MODE=${1:-build}
shift || true

APT_PACKAGES=(build-essential cmake ninja-build git python3 python3-venv python3-dev
  libeigen3-dev libnanoflann-dev libceres-dev libtbb-dev libgtest-dev clang-format)
# ROS 1 from Debian for `legofn ros` and its tests (62 packages, 5.4 MB download, 24 MB on
# disk on Debian 12). nav_msgs is not among them: python3-nav-msgs pulls in 140 MB of Boost
# headers, and the node builds those two message types itself (legofn/ros/ros1.py).
ROS_APT_PACKAGES=(python3-rospy python3-roslaunch python3-rosbag python3-rosnode python3-rosservice
  python3-rostopic rosout python3-sensor-msgs python3-std-srvs python3-tf2-msgs
  python3-visualization-msgs)
if [[ $MODE == test ]]; then APT_PACKAGES+=(chromium); fi
if [[ $MODE == test || $MODE == ros ]]; then APT_PACKAGES+=("${ROS_APT_PACKAGES[@]}"); fi

log() { printf '\033[1m[setup]\033[0m %s\n' "$*"; }

install_apt() {
  local missing=()
  for p in "${APT_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [[ ${#missing[@]} -eq 0 ]] && return 0
  local SUDO=""
  [[ $(id -u) -ne 0 ]] && SUDO=sudo
  log "installing distribution packages: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

install_venv() {
  local py=/usr/bin/python3
  [[ -x $py ]] || py=$(command -v python3)
  if [[ ! -x .venv/bin/python ]]; then
    log "creating virtual environment .venv"
    "$py" -m venv .venv
  fi
  # Re-install Python dependencies only when the requirement list changed.
  local stamp=.venv/.legofn-deps
  local want
  want=$(sha256sum pyproject.toml scripts/requirements-dev.txt | sha256sum | cut -c1-16)
  if [[ ! -f $stamp || $(cat "$stamp") != "$want" ]]; then
    log "installing Python dependencies"
    .venv/bin/pip install -q --upgrade pip
    .venv/bin/pip install -q -r scripts/requirements-dev.txt
    echo "$want" >"$stamp"
  fi
}

build() {
  # Persistent build dir (build/py, see pyproject.toml): only changed sources are recompiled.
  log "building legofn (C++ core, bindings, package)"
  mkdir -p build
  flock build/.install.lock .venv/bin/pip install -q --no-build-isolation --no-deps -e . \
    -Ccmake.define.CMAKE_BUILD_PARALLEL_LEVEL="$(nproc)"
}

install_apt
install_venv
build

case $MODE in
  build) ;;
  ros)
    log "ROS 1 installed: roscore & .venv/bin/legofn ros --sensor rs16 --points-topic /points_raw"
    log "or: ROS_PACKAGE_PATH=$ROOT/ros:\${ROS_PACKAGE_PATH:-} roslaunch ros/legofn.launch" ;;
  demo) exec .venv/bin/legofn demo "$@" ;;
  test) exec bash scripts/test.sh "$@" ;;
  *) echo "usage: $0 [build|demo|test|ros]" >&2; exit 2 ;;
esac
