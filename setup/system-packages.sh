#!/usr/bin/env bash
# Make sure the Debian packages given as arguments are installed, before anything else runs.
# Missing ones are installed with apt-get when we are root or `sudo -n` works; otherwise one
# line says what to run, and we exit 2. The Makefile owns the list (SYSTEM_PACKAGES).
# APT_GET overrides the installer (the tests use it to see the command without running it).
set -u
missing=()
if ! command -v dpkg-query >/dev/null 2>&1; then
  echo "note: not a Debian system; make sure these are installed: $*" >&2
  exit 0
fi
for pkg in "$@"; do
  status=$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null)
  [ "$status" = "install ok installed" ] || missing+=("$pkg")
done
[ ${#missing[@]} -eq 0 ] && exit 0

apt_get=${APT_GET:-apt-get}
if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  sudo=(sudo -n)
else
  echo "error: missing system packages: ${missing[*]}; run: sudo apt-get install -y ${missing[*]}" >&2
  exit 2
fi
echo "installing system packages: ${missing[*]}" >&2
export DEBIAN_FRONTEND=noninteractive
# A fresh machine has no package lists yet; update only if the install cannot find a package.
"${sudo[@]}" $apt_get install -y -qq "${missing[@]}" >/dev/null 2>&1 \
  || { "${sudo[@]}" $apt_get update -qq && "${sudo[@]}" $apt_get install -y -qq "${missing[@]}" >/dev/null; } \
  || { echo "error: could not install ${missing[*]} with apt-get; install them and rerun" >&2; exit 2; }
