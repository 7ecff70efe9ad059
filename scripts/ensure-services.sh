#!/usr/bin/env bash
# Make sure what the test suite talks to is there: PostgreSQL at 127.0.0.1:5432, Debian's Chromium, node.
# Safe to run repeatedly; installs only what is missing. In CI (CI=true) a missing service is an error.
set -euo pipefail

pg_up() { pg_isready -q -h 127.0.0.1 -p 5432 2>/dev/null; }
if command -v pg_isready >/dev/null 2>&1 && ! pg_up; then
  echo "ensure-services: starting PostgreSQL"
  pg_ctlcluster --skip-systemctl-redirect "$(ls /etc/postgresql | head -n 1)" main start || true
  for _ in $(seq 1 30); do pg_up && break; sleep 1; done
fi
if ! pg_up; then
  echo "ensure-services: PostgreSQL is not reachable at 127.0.0.1:5432" >&2
  [ "${CI:-}" = "true" ] && exit 1
fi

apt_updated=0
need_pkg() {  # need_pkg BINARY PACKAGE
  if ! command -v "$1" >/dev/null 2>&1; then
    if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
      if [ "$apt_updated" = 0 ]; then apt-get update -qq; apt_updated=1; fi
      echo "ensure-services: installing $2"
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$2" >/dev/null
    fi
  fi
  if ! command -v "$1" >/dev/null 2>&1; then
    echo "ensure-services: $1 is missing (install Debian's $2)" >&2
    [ "${CI:-}" = "true" ] && exit 1
  fi
  return 0
}
need_pkg chromium chromium
need_pkg node nodejs
exit 0
