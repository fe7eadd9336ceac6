# Build and install the interface packages into the venv prefix with the real rosidl pipeline
# (ament_cmake + rosidl_generate_interfaces): Jazzy's std_srvs and diagnostic_msgs (msg_defs/vendor/:
# the registry has no Jazzy wheel of them), then irf_gait_msgs (msg_defs/). See shared notes: the
# venv built from the ros-jazzy-* wheels is a ROS install prefix, once two traps are handled:
#  1. the wheels' CMake export files name the include dirs of the machine that built them; they are
#     rewritten to this interpreter's Python and numpy include dirs (idempotent);
#  2. catkin_pkg validates package.xml (a real-looking maintainer e-mail), done in msg_defs/.
set -euo pipefail
venv=$(cd "$1" && pwd)
defs=$(cd "$(dirname "$0")/../msg_defs" && pwd)
py="$venv/bin/python"

py_inc=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
np_inc=$("$py" -c 'import numpy; print(numpy.get_include())')
# Trap 1: replace the foreign include paths in every exported CMake file that names them.
{ grep -l -r --include="*.cmake" -e "/opt/python/cp311-cp311" "$venv/share" 2>/dev/null || true; } | while read -r f; do
  sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${np_inc}#g" \
         -e "s#/opt/python/cp311-cp311/include/python3.11#${py_inc}#g" "$f"
done

build_package() {  # build_package SOURCE_DIR NAME
  local src=$1 build="$venv/build/$2"
  mkdir -p "$build"
  AMENT_PREFIX_PATH="$venv" cmake -S "$src" -B "$build" \
    -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
    -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release >"$build.log" 2>&1 \
    || { tail -30 "$build.log"; exit 1; }
  make -C "$build" -j2 install >>"$build.log" 2>&1 || { tail -30 "$build.log"; exit 1; }
}

build_package "$defs/vendor/std_srvs" std_srvs
build_package "$defs/vendor/diagnostic_msgs" diagnostic_msgs
build_package "$defs" irf_gait_msgs
"$py" -c 'from irf_gait_msgs.msg import TurnCommand, ComState, GaitSetpoint, PlannerStatus
from irf_gait_msgs.action import Walk
from std_srvs.srv import Trigger
from diagnostic_msgs.msg import DiagnosticArray' \
  || { echo "the interface packages built but do not import" >&2; exit 1; }
echo "std_srvs, diagnostic_msgs and irf_gait_msgs installed into $venv"
