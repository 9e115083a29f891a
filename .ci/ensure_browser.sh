#!/usr/bin/env bash
# Installs Debian's chromium and chromium-driver for the replay's browser test when they are
# missing (needs root and the Debian package registry). Never fails the build: without a
# browser the browser test is skipped and says why.
if command -v chromium >/dev/null 2>&1 && command -v chromedriver >/dev/null 2>&1; then
  exit 0
fi
if [ "$(id -u)" != "0" ] || ! command -v apt-get >/dev/null 2>&1; then
  echo "ensure_browser: no chromium/chromedriver, and not root or no apt-get: the browser test will be skipped" >&2
  exit 0
fi
echo "ensure_browser: installing Debian's chromium and chromium-driver for the replay's browser test (once, ~90 s; apt-get as root)" >&2
export DEBIAN_FRONTEND=noninteractive
(apt-get update -qq && apt-get install -y -qq chromium chromium-driver >/dev/null) \
  || echo "ensure_browser: installation failed; the browser test will be skipped" >&2
exit 0
