#!/usr/bin/env bash
# Opens a case study's report.html in headless Chromium (Debian's `chromium`) and checks what a
# reader would see: the page renders (a screenshot is written), every figure loads (the page's own
# script counts them: data-figures-loaded="n/n", n > 0), no console message of level error, and
# nothing is fetched from the network (the page is self-contained: no http(s) src or href in it).
# Usage: scripts/report/check-report-html.sh DIR/report.html SCREENSHOT.png
set -euo pipefail
html=$(realpath "$1")
shot=$(realpath -m "$2")
browser=${CHROMIUM:-chromium}
profile=$(mktemp -d)
trap 'rm -rf "$profile"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
    --disable-background-networking --disable-component-update --disable-sync
    --user-data-dir="$profile" --virtual-time-budget=10000)
if grep -Eq '(src|href)="https?:' "$html"; then
    echo "report.html fetches from the network:"; grep -Eo '(src|href)="https?:[^"]*' "$html" | head
    exit 1
fi
dom=$("$browser" "${flags[@]}" --enable-logging=stderr --v=0 --dump-dom "file://$html" 2>"$profile/log")
loaded=$(printf '%s' "$dom" | grep -Eo 'data-figures-loaded="[0-9]+/[0-9]+"' | head -1 | grep -Eo '[0-9]+/[0-9]+' || true)
if [ -z "$loaded" ]; then
    echo "report.html: the page's figure count did not run (no data-figures-loaded)"; exit 1
fi
n=${loaded%/*}; m=${loaded#*/}
if [ "$m" -eq 0 ] || [ "$n" -ne "$m" ]; then
    echo "report.html: $loaded figures loaded"; exit 1
fi
if grep -E 'CONSOLE|Uncaught' "$profile/log" | grep -Eiq 'error|uncaught'; then
    echo "report.html: console errors:"; grep -E 'CONSOLE|Uncaught' "$profile/log"; exit 1
fi
"$browser" "${flags[@]}" --hide-scrollbars --window-size=1400,2400 --screenshot="$shot" "file://$html" 2>/dev/null
test -s "$shot"
echo "report.html: rendered, $loaded figures loaded, no console error; screenshot $shot"
