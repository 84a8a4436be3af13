#!/usr/bin/env bash
# Take docs/img/live_layout.png: ftnav's Foxglove layout on `ftnav run default --live`, rendered by
# Foxglove Studio 1.48.0 (the web build inside the npm package @foxglove/studio-base, MPL-2.0) in
# headless chromium. See scripts/live_screenshot.mjs for the steps.
#
# Not run by the tests or CI, and nothing it installs is a dependency of ftnav: the node packages go
# to $FTNAV_LIVESNAP_NODE (default /tmp/ftnav-livesnap-node), chromium comes from Debian
# (`apt-get install chromium`). Needs ftnav with the `live` extra in $FTNAV_PYTHON (default python).
#
# Usage (from the repository root):
#   scripts/live_screenshot.sh [--out docs/img/live_layout.png] [--scenario default] [--at-s 11] ...
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
node_dir="${FTNAV_LIVESNAP_NODE:-/tmp/ftnav-livesnap-node}"
chromium="${CHROMIUM:-/usr/bin/chromium}"

command -v node >/dev/null || { echo "live_screenshot: node is not installed" >&2; exit 1; }
command -v npm >/dev/null || { echo "live_screenshot: npm is not installed" >&2; exit 1; }
[ -x "$chromium" ] || { echo "live_screenshot: no chromium at $chromium (apt-get install chromium, or set CHROMIUM)" >&2; exit 1; }

if [ ! -f "$node_dir/node_modules/@foxglove/studio-base/assets/index.js" ] || \
   [ ! -f "$node_dir/node_modules/playwright-core/package.json" ]; then
  mkdir -p "$node_dir"
  [ -f "$node_dir/package.json" ] || echo '{"name": "ftnav-livesnap", "private": true}' > "$node_dir/package.json"
  # Exact versions: studio-base 1.48.0's bundle expects react / react-dom 17 as its externals.
  npm install --prefix "$node_dir" --no-audit --no-fund --silent \
    @foxglove/studio-base@1.48.0 react@17.0.2 react-dom@17.0.2 ws@8 playwright-core@1
fi

NODE_PATH="$node_dir/node_modules" exec node "$here/live_screenshot.mjs" --chromium "$chromium" "$@"
