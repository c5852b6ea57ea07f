#!/usr/bin/env bash
# Install the playground's npm packages (web/package-lock.json) with `npm ci`, or say in one
# line what is missing and exit 2. The Makefile runs this for `make book`, `make test` and
# `make bench` whenever the lock is newer than the install.
set -u
cd "$(dirname "$0")/../web" || exit 2
if ! command -v npm >/dev/null 2>&1; then
  echo "error: npm not found; the playground (web/) needs Node 20 and npm: sudo apt-get install -y nodejs npm" >&2
  exit 2
fi
npm ci --no-audit --no-fund --loglevel=error || { echo "error: npm ci failed in web/ (see above)" >&2; exit 2; }
touch node_modules/.package-lock.json  # the Makefile's stamp: newer than the lock now
