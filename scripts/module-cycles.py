#!/usr/bin/env python3
"""Fails when modules of a crate use each other in a cycle, at two levels.

Top-level modules: `a` uses `b` when a file of `a` (a.rs or a/...) names
`crate::b`. Files: a file uses another when it names a path (`crate::...`,
`super::...`, grouped `{...}` imports included) that resolves to that file's
module; a file and its own parent or child modules are not counted (a parent
re-exporting its children, a child using its parent's types is how Rust
modules are built). Doc links count too, so that a cycle cannot hide in a
link. Run by `make lint`:

    python3 scripts/module-cycles.py [REPO]
"""
import glob
import os
import re
import sys


def module_of(src, f):
    r = os.path.relpath(f, src)[:-3].split('/')
    if r[-1] in ('mod', 'lib', 'main'):
        r = r[:-1]
    return tuple(r)


def top_level_graph(crate):
    src = os.path.join(crate, 'src')
    g = {}
    for f in glob.glob(src + '/**/*.rs', recursive=True):
        m = module_of(src, f)
        if not m:
            continue
        deps = set(re.findall(r'crate::([a-z_0-9]+)', open(f).read()))
        g.setdefault(m[0], set()).update(d for d in deps if d != m[0])
    return g


PATH = re.compile(r'\b(crate|super)((?:::[A-Za-z_0-9]+)+|::\{[^}]*\})')


def file_graph(crate):
    src = os.path.join(crate, 'src')
    files = {module_of(src, f): f for f in glob.glob(src + '/**/*.rs', recursive=True)}
    g = {}
    for me, f in files.items():
        deps = set()
        for m in PATH.finditer(open(f).read()):
            base = () if m.group(1) == 'crate' else me[:-1]
            tail = m.group(2)
            if tail.startswith('::{'):
                items = [i.strip().split(' ')[0] for i in tail[3:-1].split(',')]
                paths = [i.split('::') for i in items if i]
            else:
                paths = [tail[2:].split('::')]
            for p in paths:
                full = list(base)
                for s in p:
                    if s == 'super':
                        full = full[:-1]
                    elif s:
                        full.append(s)
                while full and tuple(full) not in files:
                    full.pop()
                t = tuple(full)
                related = t == me[:len(t)] or me == t[:len(me)]
                if t in files and not related:
                    deps.add(t)
        g[me] = deps
    return g


def cycles(g):
    found, color, stack = [], {}, []

    def dfs(u):
        color[u] = 1
        stack.append(u)
        for v in sorted(g.get(u, ())):
            if v not in g:
                continue
            if color.get(v) == 1:
                found.append(stack[stack.index(v):] + [v])
            elif not color.get(v):
                dfs(v)
        color[u] = 2
        stack.pop()

    for u in sorted(g):
        if not color.get(u):
            dfs(u)
    return found


def name(m):
    return m if isinstance(m, str) else '/'.join(m) or 'lib'


root = sys.argv[1] if len(sys.argv) > 1 else '.'
crates = sorted(glob.glob(root + '/crates/*'))
bad = 0
for c in crates:
    for level, g in (('module', top_level_graph(c)), ('file', file_graph(c))):
        for x in cycles(g):
            print(f"{level} cycle in {os.path.basename(c)}: {' -> '.join(map(name, x))}")
            bad += 1
if bad:
    sys.exit(1)
print(f"no module or file cycle in {len(crates)} crates")
