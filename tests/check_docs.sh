#!/bin/sh
# Check the documentation's relative links: every [text](path) and ![alt](path) in README.md,
# docs/*.md and scenes/FORMAT.md must name a file or directory that exists (relative to the page),
# and a #anchor into a Markdown page must match one of its headings as GitHub spells anchors
# (lower case, punctuation but '-' and '_' dropped, spaces as '-'). Links inside fenced code
# blocks and inline code are not links. Also fails on references to files outside the
# repository that a clone does not have. Run from the repository root: sh tests/check_docs.sh
# Exits 1 and names each bad link (page:line: target) when any is found.
set -u
cd "$(dirname "$0")/.." || exit 2
LC_ALL=C
export LC_ALL

pages="README.md scenes/FORMAT.md"
for f in docs/*.md; do
    [ -f "$f" ] && pages="$pages $f"
done

# The anchors of a Markdown page, one a line (GitHub's rule; a repeated heading gets -1, -2).
anchors() {
    awk '
        /^```/ { fence = !fence; next }
        fence { next }
        /^#+ / {
            h = $0
            sub(/^#+ +/, "", h)
            sub(/ +#* *$/, "", h)
            h = tolower(h)
            out = ""
            for (i = 1; i <= length(h); i++) {
                c = substr(h, i, 1)
                if (index("abcdefghijklmnopqrstuvwxyz0123456789_-", c) > 0 || c !~ /[\001-\177]/)
                    out = out c
                else if (c == " ")
                    out = out "-"
            }
            if (out in seen) { seen[out]++; print out "-" seen[out] }
            else { seen[out] = 0; print out }
        }
    ' "$1"
}

# page:line:target for every relative link of a page.
links() {
    awk -v page="$1" '
        /^```/ { fence = !fence; next }
        fence { next }
        {
            line = $0
            gsub(/`[^`]*`/, "", line)
            while (match(line, /\]\([^)]*\)/)) {
                target = substr(line, RSTART + 2, RLENGTH - 3)
                line = substr(line, RSTART + RLENGTH)
                sub(/ +"[^"]*"$/, "", target)
                if (target ~ /^[a-z]+:/ || target == "")
                    continue
                print page ":" NR ":" target
            }
        }
    ' "$1"
}

tmp=$(mktemp) || exit 2
trap 'rm -f "$tmp"' EXIT
bad=0
for page in $pages; do
    dir=$(dirname "$page")
    links "$page" >"$tmp"
    while IFS= read -r entry; do
        target=${entry#*:*:}
        path=${target%%#*}
        anchor=
        case $target in *'#'*) anchor=${target#*#} ;; esac
        if [ -z "$path" ]; then
            file=$page
        else
            file=$dir/$path
        fi
        if [ ! -e "$file" ]; then
            echo "$entry: no such file ($file)"
            bad=1
            continue
        fi
        if [ -n "$anchor" ]; then
            case $file in
            *.md)
                if ! anchors "$file" | grep -qxF -- "$anchor"; then
                    echo "$entry: no heading for #$anchor in $file"
                    bad=1
                fi
                ;;
            esac
        fi
    done <"$tmp"
done

# A clone has nothing outside the repository: no page may send the reader there.
if grep -n '\.\./shared\|PAPER\.md\|SCENE-FORMAT\|STYLE\.md\|REFERENCE\.md' $pages; then
    echo "check_docs: the lines above refer to files outside the repository"
    bad=1
fi

if [ "$bad" -ne 0 ]; then
    exit 1
fi
echo "check_docs: every link resolves"
