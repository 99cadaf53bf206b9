#!/usr/bin/env bash
# Debian packages that parts of the harness load at run time, installed when
# missing (as root, with apt-get); otherwise the command that installs them.
#   render: MuJoCo's offscreen renderer on EGL, with Mesa's software
#           rasteriser where no GPU driver is present (`mbrl render`);
#   report: headless Chromium, which the report page's test screenshots.
# Usage: scripts/system-deps.sh render report
set -euo pipefail

packages=()
for need in "$@"; do
  case "$need" in
    render)
      ldconfig -p | grep -q 'libEGL.so.1 ' || packages+=(libegl1)
      ldconfig -p | grep -q 'libEGL_mesa.so.0 ' || packages+=(libegl-mesa0)
      [ -e /usr/lib/x86_64-linux-gnu/dri/swrast_dri.so ] || packages+=(libgl1-mesa-dri)
      ;;
    report)
      command -v chromium >/dev/null || packages+=(chromium)
      ;;
    *) echo "system-deps: unknown need '$need' (render, report)" >&2; exit 2 ;;
  esac
done
[ ${#packages[@]} -eq 0 ] && exit 0
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
  echo "system-deps: installing ${packages[*]} (Debian)"
  { apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${packages[@]}"; } >/dev/null
else
  echo "system-deps: missing ${packages[*]}; install them (Debian: sudo apt-get install ${packages[*]}); the tests of render and report fail without them" >&2
fi
