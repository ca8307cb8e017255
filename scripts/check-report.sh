#!/usr/bin/env bash
# Renders a report and its figures in headless Chromium and checks them.
#
#   scripts/check-report.sh DIR
#
# DIR holds report.html, or SVG files (at any depth), or both. Checks:
#   1. report.html has no reference to an external resource (no http:/https:/file: URL, no
#      src=, no href= other than "#..." anchors, no @import, no <script>);
#   2. Chromium loads report.html (--dump-dom) and every <svg id="..."> of the source is in the
#      rendered DOM;
#   3. a screenshot DIR/report.png is taken and is a non-empty PNG;
#   4. text boxes: in report.html and in every *.svg under DIR, the rendered box of every
#      non-empty <text> element (getBoundingClientRect, with the real font) lies inside the box
#      of its own <svg> element and of the outermost <svg> holding it (0.5 px tolerance). Each
#      text outside is listed with its file (or figure id) and its boxes.
# Exit codes: 0 pass, 1 a check failed, 2 usage, 77 skipped (Chromium not installed).
# The browser profile is a fresh temporary directory; network features are disabled.
# CHECK_REPORT_DUMP=FILE also writes every text element (file, text, rendered length along the
# baseline, box height, font size, weight; tab-separated) to FILE.
set -u

if [ $# -ne 1 ]; then
    echo "usage: $0 DIR   (DIR contains report.html and/or SVG files)" >&2
    exit 2
fi
dir=$1
if [ ! -d "$dir" ]; then
    echo "check-report: $dir is not a directory" >&2
    exit 1
fi
html="$dir/report.html"
abs_dir=$(cd "$dir" && pwd)
mapfile -t svgs < <(cd "$dir" && find . -name '*.svg' -type f | sed 's|^\./||' | LC_ALL=C sort)
if [ ! -f "$html" ] && [ "${#svgs[@]}" -eq 0 ]; then
    echo "check-report: neither $html nor any *.svg in $dir" >&2
    exit 1
fi

chromium=${CHROMIUM:-/usr/bin/chromium}
if [ ! -x "$chromium" ]; then
    echo "check-report: SKIPPED: $chromium not found." >&2
    echo "  Install Debian's chromium package:  apt-get update && apt-get install -y chromium" >&2
    echo "  (or set CHROMIUM=/path/to/chromium)" >&2
    exit 77
fi

fail=0
profile=$(mktemp -d)
work=$(mktemp -d)
trap 'rm -rf "$profile" "$work"' EXIT
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run
    --disable-background-networking --disable-component-update --disable-sync
    --user-data-dir="$profile")

# The text-box check, appended to a copy of each page (the sources themselves hold no script).
cat >"$work/check.js" <<'EOF'
<script>
(function () {
  var out = [], dump = [], n = 0;
  var tol = 0.5;
  // The viewport of an <svg> element in client coordinates: its viewBox (or width × height)
  // through its screen CTM. (getBoundingClientRect of a nested <svg> is the box of its content,
  // which would grow with the very text that leaves it.)
  function viewport(svg) {
    var m = svg.getScreenCTM();
    var vb = svg.viewBox && svg.viewBox.baseVal;
    var x = 0, y = 0, w = svg.width.baseVal.value, h = svg.height.baseVal.value;
    if (vb && vb.width > 0 && vb.height > 0) { x = vb.x; y = vb.y; w = vb.width; h = vb.height; }
    var a = new DOMPoint(x, y).matrixTransform(m), b = new DOMPoint(x + w, y + h).matrixTransform(m);
    return { left: Math.min(a.x, b.x), right: Math.max(a.x, b.x), top: Math.min(a.y, b.y), bottom: Math.max(a.y, b.y) };
  }
  var texts = document.querySelectorAll('text');
  for (var i = 0; i < texts.length; i++) {
    var t = texts[i];
    if (!t.textContent.trim()) continue;
    n++;
    var b = t.getBoundingClientRect();
    var inner = t.ownerSVGElement, outer = inner;
    while (outer && outer.ownerSVGElement) outer = outer.ownerSVGElement;
    var holder = outer ? outer.closest('[data-file]') : null;
    var where = holder ? holder.getAttribute('data-file') : (outer && outer.id ? 'figure ' + outer.id : 'page');
    var cs = window.getComputedStyle(t);
    var along = t.getComputedTextLength ? t.getComputedTextLength() : NaN;
    dump.push(where + '\t' + t.textContent + '\t' + along.toFixed(2) + '\t' + b.height.toFixed(2) + '\t' + cs.fontSize + '\t' + cs.fontWeight);
    var boxes = [inner, outer];
    for (var k = 0; k < boxes.length; k++) {
      if (!boxes[k]) continue;
      var r = viewport(boxes[k]);
      if (b.left < r.left - tol || b.right > r.right + tol || b.top < r.top - tol || b.bottom > r.bottom + tol) {
        out.push('OUTSIDE ' + where + ': "' + t.textContent + '" box x ' + b.left.toFixed(1) + '..' + b.right.toFixed(1) +
          ', y ' + b.top.toFixed(1) + '..' + b.bottom.toFixed(1) + ' leaves its ' + (k === 0 ? '' : 'outermost ') + 'svg x ' +
          r.left.toFixed(1) + '..' + r.right.toFixed(1) + ', y ' + r.top.toFixed(1) + '..' + r.bottom.toFixed(1));
        break;
      }
    }
  }
  var pre = document.createElement('pre');
  pre.id = 'text-box-check';
  pre.textContent = 'CHECKED ' + n + '\n' + out.join('\n') + '\nDUMP\n' + dump.join('\n') + '\nEND';
  document.body.appendChild(pre);
})();
</script>
EOF

# Runs the text-box check on page $1 (a file under $work), labelled $2.
text_boxes() {
    local page=$1 label=$2
    local dom="$work/$(basename "$page").dom"
    if ! timeout 120 "$chromium" "${flags[@]}" --dump-dom "file://$page" >"$dom" 2>"$dom.err"; then
        echo "check-report: FAIL: chromium --dump-dom failed on $label:" >&2
        tail -5 "$dom.err" >&2
        fail=1
        return
    fi
    local body
    body=$(sed -n '/<pre id="text-box-check">/,/END<\/pre>/p' "$dom" | sed -e 's/.*<pre id="text-box-check">//' -e 's/END<\/pre>.*//')
    local checked
    checked=$(printf '%s\n' "$body" | sed -n 's/^CHECKED \([0-9]*\)$/\1/p' | head -1)
    if [ -z "$checked" ]; then
        echo "check-report: FAIL: the text-box check did not run on $label" >&2
        fail=1
        return
    fi
    local bad
    bad=$(printf '%s\n' "$body" | sed -n '/^CHECKED/,/^DUMP$/p' | grep '^OUTSIDE' || true)
    if [ -n "${CHECK_REPORT_DUMP:-}" ]; then
        printf '%s\n' "$body" | sed -n '/^DUMP$/,$p' | sed '1d' >>"$CHECK_REPORT_DUMP"
    fi
    if [ -n "$bad" ]; then
        echo "check-report: FAIL: text outside its SVG in $label:" >&2
        printf '%s\n' "$bad" | head -40 >&2
        fail=1
    fi
    echo "$checked" >>"$work/counts"
}

nids=0
if [ -f "$html" ]; then
    # 1. No external reference in the source.
    if grep -n -i -o -E '(https?|ftp|file):[^"'"'"' <>]*|src=|@import|<script' "$html" >"$work/ext"; then
        echo "check-report: FAIL: external references in $html:" >&2
        head -20 "$work/ext" >&2
        fail=1
    fi
    if grep -i -o -E '(xlink:)?href="[^#"][^"]*"' "$html" >"$work/href"; then
        echo "check-report: FAIL: non-anchor href in $html:" >&2
        head -20 "$work/href" >&2
        fail=1
    fi
    url="file://$abs_dir/report.html"

    # 2. Every figure id survives rendering.
    grep -o -E '<svg id="[^"]+"' "$html" | sed -E 's/<svg id="([^"]+)"/\1/' | sort -u >"$work/ids"
    nids=$(wc -l <"$work/ids")
    if ! timeout 120 "$chromium" "${flags[@]}" --dump-dom "$url" >"$work/dom.html" 2>"$work/dom.err"; then
        echo "check-report: FAIL: chromium --dump-dom failed:" >&2
        tail -5 "$work/dom.err" >&2
        fail=1
    fi
    missing=0
    while read -r id; do
        [ -z "$id" ] && continue
        if ! grep -q -E "<svg[^>]* id=\"$id\"" "$work/dom.html"; then
            echo "check-report: FAIL: figure $id missing from the rendered DOM" >&2
            missing=$((missing + 1))
        fi
    done <"$work/ids"
    [ "$missing" -ne 0 ] && fail=1
    if ! grep -q '</body>' "$work/dom.html"; then
        echo "check-report: FAIL: rendered DOM has no body" >&2
        fail=1
    fi

    # 3. Screenshot.
    png="$dir/report.png"
    rm -f "$png"
    timeout 120 "$chromium" "${flags[@]}" --hide-scrollbars --window-size=1200,1600 \
        --screenshot="$png" "$url" >/dev/null 2>"$work/shot.err"
    if [ ! -s "$png" ] || [ "$(head -c 8 "$png" | od -An -tx1 | tr -d ' \n')" != "89504e470d0a1a0a" ]; then
        echo "check-report: FAIL: no PNG screenshot at $png" >&2
        tail -5 "$work/shot.err" >&2
        fail=1
    fi

    # 4a. Text boxes of the report's inline figures (a copy with the check appended).
    sed -e '/<\/body>/{' -e "r $work/check.js" -e '}' "$html" >"$work/report-check.html"
    if ! grep -q 'text-box-check' "$work/report-check.html"; then
        cat "$work/check.js" >>"$work/report-check.html"
    fi
    text_boxes "$work/report-check.html" "$html"
fi

# 4b. Text boxes of every SVG file, all in one page.
if [ "${#svgs[@]}" -gt 0 ]; then
    page="$work/svgs.html"
    {
        echo '<!DOCTYPE html><html><head><meta charset="utf-8"><style>body{margin:0;background:#fff}div.fig{margin:8px}</style></head><body>'
        for f in "${svgs[@]}"; do
            printf '<div class="fig" data-file="%s">\n' "$(printf '%s' "$f" | sed -e 's/&/\&amp;/g' -e 's/"/\&quot;/g' -e 's/</\&lt;/g')"
            sed -e 's/<?xml[^>]*>//' "$dir/$f"
            echo '</div>'
        done
        cat "$work/check.js"
        echo '</body></html>'
    } >"$page"
    text_boxes "$page" "${#svgs[@]} SVG file(s) under $dir"
fi

ntexts=0
if [ -f "$work/counts" ]; then
    ntexts=$(awk '{s += $1} END {print s + 0}' "$work/counts")
fi
if [ "$fail" -eq 0 ]; then
    msg="check-report: OK:"
    [ -f "$html" ] && msg="$msg $nids figure(s) rendered, no external reference, screenshot $dir/report.png;"
    msg="$msg ${#svgs[@]} SVG file(s); $ntexts text element(s) inside their SVG"
    echo "$msg"
fi
exit "$fail"
