#!/usr/bin/env bash
# What the browser tests (tests/report, tests/viewer) need: headless Chromium (Debian's `chromium`).
# Installs it when /usr/bin/chromium is absent and apt-get is usable; otherwise those tests skip.
set -euo pipefail
if [ -x /usr/bin/chromium ] || command -v chromium >/dev/null 2>&1; then
  echo "browser: $(chromium --version 2>/dev/null || echo chromium present)"
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "browser: no apt-get; install Chromium by hand to run the browser tests" >&2
  exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo -n"; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core
chromium --version
