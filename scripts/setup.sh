# What covtune's two set-up commands share (sourced by `scripts/app` and `scripts/test`):
# installing the Debian/Ubuntu packages and Python tools that are missing, and nothing else.
# sudo is asked for only when something is missing and this is not root.

set -euo pipefail

covtune_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# need_packages PACKAGE...: installs those of the Debian packages that are not installed.
need_packages() {
  if ! command -v dpkg-query >/dev/null 2>&1; then
    echo "covtune: not a Debian/Ubuntu system: make sure these (or your distribution's" \
      "equivalents) are installed: $*" >&2
    return 0
  fi
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "covtune: installing the missing packages: ${missing[*]}"
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null 2>&1 || {
      echo "covtune: need root to install ${missing[*]} (no sudo here); install them and run again" >&2
      exit 1
    }
    sudo=(sudo)
  fi
  "${sudo[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# need_venv DIR CHECK PACKAGE...: a Python virtual environment in DIR with PACKAGEs (pinned),
# made again when `DIR/bin/python -c CHECK` fails.
need_venv() {
  local dir=$1 check=$2
  shift 2
  if "$dir/bin/python" -c "$check" >/dev/null 2>&1; then
    return 0
  fi
  echo "covtune: installing $* into $dir"
  rm -rf "$dir"
  python3 -m venv "$dir"
  "$dir/bin/pip" install -q --disable-pip-version-check "$@"
}

# need_rust: cargo at the pinned toolchain (rust-toolchain.toml), or how to get it.
need_rust() {
  if ! command -v cargo >/dev/null 2>&1; then
    echo "covtune: no cargo: install Rust with rustup (https://rustup.rs), then run again;" \
      "the toolchain covtune pins (rust-toolchain.toml) is fetched on the first build" >&2
    exit 1
  fi
}

# The packages the app builds with (the embedded viewer's gamepad support needs libudev) and
# runs with where no GPU driver is installed (Mesa's software Vulkan and GL).
app_packages=(pkg-config libudev-dev libvulkan1 mesa-vulkan-drivers libgl1 libegl1
  libxkbcommon-x11-0)
