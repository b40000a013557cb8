#!/usr/bin/env bash
# Install the system packages langcompo needs to render ManiSkill scenes on the CPU.
#
# SAPIEN 3 needs the Vulkan extension VK_KHR_external_semaphore_fd, which Mesa's lavapipe
# (software Vulkan) has from 24.3 on. Debian 12 ships 22.3, so we take mesa-vulkan-drivers
# from bookworm-backports. Skipped when an NVIDIA Vulkan ICD is present or LANGCOMPO_SKIP_SYSTEM=1.
set -euo pipefail

if [[ "${LANGCOMPO_SKIP_SYSTEM:-0}" == "1" ]]; then
  echo "setup_system: LANGCOMPO_SKIP_SYSTEM=1, skipping system packages"; exit 0
fi
if ls /usr/share/vulkan/icd.d/nvidia_icd*.json /etc/vulkan/icd.d/nvidia_icd*.json >/dev/null 2>&1; then
  echo "setup_system: NVIDIA Vulkan driver found, not installing lavapipe"; exit 0
fi

lavapipe_version() {
  dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null | sed -E 's/^([0-9]+\.[0-9]+).*/\1/'
}
version_ok() {  # $1 >= 24.3 ?
  [[ -n "$1" ]] && printf '%s\n24.3\n' "$1" | sort -V -C -r 2>/dev/null || \
    [[ -n "$1" && "$(printf '%s\n24.3\n' "$1" | sort -V | head -n1)" == "24.3" ]]
}

current="$(lavapipe_version || true)"
if version_ok "$current" && command -v vulkaninfo >/dev/null; then
  echo "setup_system: mesa-vulkan-drivers $current already installed"; exit 0
fi

if [[ "$(id -u)" != "0" ]]; then
  SUDO="sudo"
else
  SUDO=""
fi
codename="$(. /etc/os-release && echo "${VERSION_CODENAME:-}")"
export DEBIAN_FRONTEND=noninteractive
if [[ "$codename" == "bookworm" ]]; then
  list=/etc/apt/sources.list.d/bookworm-backports.list
  if [[ ! -f "$list" ]]; then
    echo "deb http://deb.debian.org/debian bookworm-backports main" | $SUDO tee "$list" >/dev/null
  fi
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers >/dev/null
else
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq mesa-vulkan-drivers >/dev/null
fi
$SUDO apt-get install -y -qq vulkan-tools libvulkan1 ffmpeg >/dev/null || true
current="$(lavapipe_version || true)"
if ! version_ok "$current"; then
  echo "setup_system: mesa-vulkan-drivers is $current, SAPIEN needs >= 24.3 (lavapipe); install it from your distribution's backports" >&2
  exit 1
fi
echo "setup_system: mesa-vulkan-drivers $current installed"
