#!/usr/bin/env bash
# Make sure a Vulkan loader and a driver (ICD) are present; install Mesa's lavapipe and the
# Khronos validation layer with apt-get when they are not and we are root (Debian/Ubuntu).
# Also espeak-ng's library and header (lipsync --text, and its tests), packages espeak-ng
# and libespeak-ng-dev. Otherwise stop with the exact command to run. Idempotent and quiet
# when all is there.
set -euo pipefail

VULKAN_PKGS="mesa-vulkan-drivers libvulkan1 vulkan-validationlayers"
ESPEAK_PKGS="espeak-ng libespeak-ng-dev"

# No `grep -q` on a pipe here: under pipefail, grep -q exiting at the first match can kill
# ldconfig with SIGPIPE and fail the pipeline at random (CI failed that way once).
have_loader() {
    local cache
    cache=$(ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null || true)
    case "$cache" in *libvulkan.so.1*) return 0 ;; esac
    local d
    for d in /usr/lib/x86_64-linux-gnu /usr/lib/aarch64-linux-gnu /usr/lib64 /usr/lib /usr/local/lib; do
        [ -e "$d/libvulkan.so.1" ] && return 0
    done
    return 1
}
have_icd() {
    local d
    for d in /usr/share/vulkan/icd.d /etc/vulkan/icd.d /usr/local/share/vulkan/icd.d; do
        ls "$d"/*.json >/dev/null 2>&1 && return 0
    done
    [ -n "${VK_ICD_FILENAMES:-}${VK_DRIVER_FILES:-}" ]
}
have_layer() { ls /usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json >/dev/null 2>&1; }
have_vulkan() { have_loader && have_icd && have_layer; }
# espeak-ng: the shared library horde loads at run time, and the header its FFI follows.
have_espeak() {
    local cache
    cache=$(ldconfig -p 2>/dev/null || /sbin/ldconfig -p 2>/dev/null || true)
    case "$cache" in *libespeak-ng.so.1*) ;; *) return 1 ;; esac
    [ -e /usr/include/espeak-ng/speak_lib.h ]
}
list_missing() {
    missing=()
    have_loader || missing+=("Vulkan loader (libvulkan.so.1)")
    have_icd || missing+=("Vulkan driver (ICD)")
    have_layer || missing+=("validation layer")
    have_espeak || missing+=("espeak-ng (libespeak-ng.so.1 and its header)")
}

if have_vulkan && have_espeak; then
    exit 0
fi

PKGS=""
have_vulkan || PKGS="$VULKAN_PKGS"
have_espeak || PKGS="${PKGS:+$PKGS }$ESPEAK_PKGS"
list_missing
echo "setup-vulkan: missing: ${missing[*]}" >&2

if [ "$(id -u)" != 0 ]; then
    echo "setup-vulkan: run as root: apt-get update && apt-get install -y $PKGS" >&2
    exit 1
fi
if ! command -v apt-get >/dev/null; then
    echo "setup-vulkan: no apt-get here; install a Vulkan 1.3 loader, driver, VK_LAYER_KHRONOS_validation and espeak-ng by hand" >&2
    exit 1
fi
echo "setup-vulkan: installing $PKGS" >&2
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends $PKGS >/dev/null
if ! { have_vulkan && have_espeak; }; then
    list_missing
    echo "setup-vulkan: install finished but still missing: ${missing[*]}" >&2
    exit 1
fi
echo "setup-vulkan: done" >&2
