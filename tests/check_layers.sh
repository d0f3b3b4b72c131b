#!/bin/sh
# check_layers.sh: check src/'s #include graph against the layer order of docs/ARCHITECTURE.md.
#
#   sh tests/check_layers.sh [-d ARCHITECTURE.md] [SRCDIR]     (make layers)
#
# SRCDIR defaults to src; the document defaults to SRCDIR/../docs/ARCHITECTURE.md, so a copy of
# src/ next to a copy of docs/ checks as the real tree does. The order is the fenced block that
# opens with ```layers in the document: one module per line, bottom to top, the module name first.
# A file's module is its stem (render.c, render.h → render); a stem <module>_<part> that is not
# listed itself belongs to <module> (image_exr.c → image), trying the longest listed prefix first.
#
# Reported, each on its own line, compiler style:
#   - a quoted #include of a module listed above the including file's module (an upward include);
#   - a file whose module is not listed (new modules must be placed);
#   - a quoted #include of a file that is not in SRCDIR;
#   - every include cycle between modules found by a depth-first search, with the include behind
#     each step (a cycle always has an upward step too, but is reported whatever the order says).
# Exit status: 0 clean, 1 violations, 2 usage or unreadable input. POSIX sh and awk only.
set -u
LC_ALL=C
export LC_ALL

usage() {
    echo "usage: $0 [-d ARCHITECTURE.md] [SRCDIR]" >&2
    exit 2
}

doc=
while getopts d: opt; do
    case $opt in
        d) doc=$OPTARG ;;
        *) usage ;;
    esac
done
shift $((OPTIND - 1))
[ $# -le 1 ] || usage
src=${1:-src}
case $src in
    */) src=${src%/} ;;
esac
if [ -z "$doc" ]; then
    doc=$(dirname "$src")/docs/ARCHITECTURE.md
    doc=${doc#./}
fi
if [ ! -d "$src" ]; then
    echo "check_layers: $src: not a directory" >&2
    exit 2
fi
if [ ! -r "$doc" ]; then
    echo "check_layers: $doc: cannot read the layer order" >&2
    exit 2
fi
set -- "$src"/*.[ch]
if [ ! -e "$1" ]; then
    echo "check_layers: $src: no .c or .h files" >&2
    exit 2
fi

exec awk -v doc="$doc" -v src="$src" '
function stem_of(path,    s) {
    s = path
    sub(/.*\//, "", s)
    sub(/\.[^.]*$/, "", s)
    return s
}
# The module a file stem belongs to: the stem when listed, else its longest listed prefix that
# ends before an underscore; "" when there is none.
function module_of(stem,    s, i, p) {
    s = stem
    while (!(s in layer)) {
        p = 0
        for (i = 1; i <= length(s); i++) {
            if (substr(s, i, 1) == "_") {
                p = i
            }
        }
        if (p <= 1) {
            return ""
        }
        s = substr(s, 1, p - 1)
    }
    return s
}
function problem(msg) {
    print msg
    nproblems++
}
function add_node(m) {
    if (!(m in is_node)) {
        is_node[m] = 1
        if (!(m in layer)) {
            extra[++nextra] = m
        }
    }
}
function read_doc(    line, n, f, name, in_block, block_seen) {
    n = 0
    while ((getline line < doc) > 0) {
        n++
        if (!in_block) {
            if (line ~ /^```layers[ \t]*$/) {
                if (block_seen) {
                    problem(doc ":" n ": a second ```layers block; keep one")
                }
                in_block = 1
                block_seen = 1
            }
            continue
        }
        if (line ~ /^```/) {
            in_block = 0
            continue
        }
        if (line ~ /^[ \t]*$/ || line ~ /^[ \t]*#/) {
            continue
        }
        split(line, f, " ")
        name = f[1]
        if (name !~ /^[a-z][a-z0-9_]*$/) {
            problem(doc ":" n ": expected a module name ([a-z][a-z0-9_]*) first, got \"" name "\"")
            continue
        }
        if (name in layer) {
            problem(doc ":" n ": module " name " is listed twice (first on line " \
                    layer_line[name] ")")
            continue
        }
        layer[name] = ++nlayers
        layer_line[name] = n
        order[nlayers] = name
    }
    close(doc)
    return block_seen && !in_block && nlayers > 0
}
# Tarjan: v and every module reachable from it get a strongly connected component; a component
# of more than one module holds a cycle, reported once.
function strong(v,    nb, n, i, w, members, size) {
    idx[v] = ++counter
    low[v] = idx[v]
    tstack[++tsp] = v
    on_stack[v] = 1
    n = split(adj[v], nb, " ")
    for (i = 1; i <= n; i++) {
        w = nb[i]
        if (!(w in idx)) {
            strong(w)
            if (low[w] < low[v]) {
                low[v] = low[w]
            }
        } else if (on_stack[w] && idx[w] < low[v]) {
            low[v] = idx[w]
        }
    }
    if (low[v] == idx[v]) {
        ncomp++
        size = 0
        do {
            w = tstack[tsp--]
            on_stack[w] = 0
            comp[w] = ncomp
            size++
        } while (w != v)
        if (size > 1) {
            report_cycle(ncomp, size)
        }
    }
}
# One shortest cycle of component c through its lowest module (breadth first, includes in file
# order), each step with the include behind it.
function report_cycle(c, size,    i, start, q, head, tail, u, nb, n, k, w, last, path, sites, \
                      len, step, names) {
    start = ""
    for (i = 1; i <= nlayers && start == ""; i++) {
        if ((order[i] in comp) && comp[order[i]] == c) {
            start = order[i]
        }
    }
    for (i = 1; i <= nextra && start == ""; i++) {
        if (comp[extra[i]] == c) {
            start = extra[i]
        }
    }
    head = 1
    tail = 1
    q[1] = start
    last = ""
    while (head <= tail && last == "") {
        u = q[head++]
        n = split(adj[u], nb, " ")
        for (k = 1; k <= n && last == ""; k++) {
            w = nb[k]
            if (comp[w] != c) {
                continue
            }
            if (w == start) {
                last = u
            } else if (!((c, w) in parent)) {
                parent[c, w] = u
                q[++tail] = w
            }
        }
    }
    len = 0
    for (u = last; u != start; u = parent[c, u]) {
        step[++len] = u
    }
    step[++len] = start
    path = start
    sites = ""
    u = start
    for (k = len - 1; k >= 0; k--) {
        w = k > 0 ? step[k] : start
        path = path " -> " w
        sites = sites "\n  " edge[u, w]
        u = w
    }
    if (size > len) {
        names = ""
        for (i = 1; i <= nlayers; i++) {
            if ((order[i] in comp) && comp[order[i]] == c) {
                names = names (names == "" ? "" : ", ") order[i]
            }
        }
        for (i = 1; i <= nextra; i++) {
            if (comp[extra[i]] == c) {
                names = names (names == "" ? "" : ", ") extra[i]
            }
        }
        sites = sites "\n  (one of the cycles among " names ")"
    }
    problem("check_layers: include cycle: " path sites)
    ncycles++
}
BEGIN {
    if (!read_doc()) {
        print doc ": expected one ```layers block (closed by ```) listing the modules bottom to top"
        aborted = 1
        exit 2
    }
    for (i = 1; i < ARGC; i++) {
        path = ARGV[i]
        name = path
        sub(/.*\//, "", name)
        present[name] = 1
        m = module_of(stem_of(path))
        if (m == "") {
            m = stem_of(path)
            problem(path ":1: module " m " is not listed in " doc \
                    ": add a line for it to the layers block, at its place bottom to top")
            nunlisted++
        }
        file_module[path] = m
        add_node(m)
    }
}
FNR == 1 {
    file = FILENAME
    mod = file_module[file]
}
/^[ \t]*#[ \t]*include[ \t]*"/ {
    inc = $0
    sub(/^[^"]*"/, "", inc)
    sub(/".*$/, "", inc)
    if (!(inc in present)) {
        problem(file ":" FNR ": includes \"" inc "\", which is not a .c or .h file in " src "/")
        next
    }
    to = file_module[src "/" inc]
    if (to == mod) {
        next
    }
    if (!((mod, to) in edge)) {
        edge[mod, to] = file ":" FNR ": includes \"" inc "\""
        adj[mod] = adj[mod] " " to
    }
    if ((mod in layer) && (to in layer) && layer[to] > layer[mod]) {
        problem(file ":" FNR ": includes \"" inc "\" (module " to ", layer " layer[to] \
                ") from module " mod " (layer " layer[mod] "): an upward include")
        nupward++
    }
}
END {
    if (aborted) {
        exit 2
    }
    for (i = 1; i <= nlayers; i++) {
        if ((order[i] in is_node) && !(order[i] in idx)) {
            strong(order[i])
        }
    }
    for (i = 1; i <= nextra; i++) {
        if (!(extra[i] in idx)) {
            strong(extra[i])
        }
    }
    if (nproblems > 0) {
        print "check_layers: " nproblems " problem(s): " nupward + 0 " upward include(s), " \
              ncycles + 0 " cycle(s), " nunlisted + 0 " unlisted module file(s); the order is" \
              " the ```layers block of " doc
        exit 1
    }
}
' "$@" >&2
