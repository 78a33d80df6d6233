#!/usr/bin/env bash
# Installs Leela's udev rules (config/udev/20-leela_USB.rules) on the robot and applies them to
# the devices already plugged in:  sudo bash scripts/install_udev_rules.sh
# Afterwards /dev/usbLidar, /dev/usbLeela and /dev/usbDock point at the right CP2102 ports (group
# dialout: `sudo usermod -aG dialout $USER`, then log in again).
set -euo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RULES="$REPO/config/udev/20-leela_USB.rules"
DEST="${UDEV_RULES_DIR:-/etc/udev/rules.d}"
[ "$(id -u)" -eq 0 ] || { echo "install_udev_rules: run as root (sudo)" >&2; exit 1; }
install -m 0644 "$RULES" "$DEST/20-leela_USB.rules"
echo "install_udev_rules: installed $DEST/20-leela_USB.rules"
if command -v udevadm >/dev/null && [ -z "${UDEV_RULES_DIR:-}" ]; then
  udevadm control --reload-rules
  udevadm trigger --subsystem-match=tty --action=add
  echo "install_udev_rules: rules reloaded; present now:"
  ls -l /dev/usbLidar /dev/usbLeela /dev/usbDock 2>/dev/null || echo "  (none of the three is plugged in)"
fi
