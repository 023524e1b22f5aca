#!/usr/bin/env python3
"""Fails when a crate's top-level modules use each other in a cycle.

A module `a` uses `b` when a file of `a` (a.rs or a/...) names `crate::b`;
doc links count too, so that a cycle cannot hide in a link. Run by
`make lint`:

    python3 scripts/module-cycles.py [REPO]
"""
import re,sys,os,glob
def mods(crate):
    src=os.path.join(crate,'src')
    files=[f for f in glob.glob(src+'/**/*.rs',recursive=True)]
    def top(f):
        r=os.path.relpath(f,src).replace('.rs','')
        parts=r.split('/')
        return parts[0]
    g={}
    for f in files:
        m=top(f)
        if m in('lib','main'): continue
        txt=open(f).read()
        deps=set(re.findall(r'crate::([a-z_0-9]+)',txt))
        g.setdefault(m,set()).update(d for d in deps if d!=m)
    return g
def cycles(g):
    out=[]
    for a in g:
        for b in g[a]:
            if a in g.get(b,()) and a<b: out.append((a,b))
    # longer cycles via DFS
    color={}; stack=[]
    found=[]
    def dfs(u):
        color[u]=1; stack.append(u)
        for v in g.get(u,()):
            if v not in g: continue
            if color.get(v)==1: found.append(stack[stack.index(v):]+[v])
            elif not color.get(v): dfs(v)
        color[u]=2; stack.pop()
    for u in g:
        if not color.get(u): dfs(u)
    return found
root=sys.argv[1] if len(sys.argv)>1 else '.'
bad=0
for c in sorted(glob.glob(root+'/crates/*')):
    for x in cycles(mods(c)):
        print(f"module cycle in {os.path.basename(c)}: {' -> '.join(x)}")
        bad+=1
if bad:
    sys.exit(1)
print(f"no module cycle in {len(glob.glob(root+'/crates/*'))} crates")
