# Source this file (bash) to use the pip-installed ROS 2 Jazzy and the built workspace:
#   source scripts/env.sh
# It activates the virtual environment, points the ament index at it, and sources install/.
_mrfob_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_mrfob_venv="${MRFOB_VENV:-$_mrfob_root/.venv}"
if [ ! -f "$_mrfob_root/install/setup.bash" ]; then
  echo "mrfob: not set up yet; run: make setup" >&2
  return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="$_mrfob_venv"
export PATH="$_mrfob_venv/bin:$PATH"
# The wheels' typesupport registry lives in the venv's share/ament_index.
export AMENT_PREFIX_PATH="$_mrfob_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$_mrfob_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
# shellcheck disable=SC1091
source "$_mrfob_root/install/setup.bash"
unset _mrfob_root _mrfob_venv
