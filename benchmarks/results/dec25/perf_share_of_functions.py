"""Share of a `perf record`'s samples by function, through inlining (addr2line -i).

Usage: python perf_share_of_functions.py PERF_DATA BINARY f1,f2,...
Each sample counts for the first of f1, f2, ... found in its inline chain, or for "other"
(docs/performance.md, 25 Dec: profile_fd.txt). The binary needs line tables
(CARGO_PROFILE_RELEASE_DEBUG=line-tables-only).
"""
import subprocess,collections,sys,re
data,binary=sys.argv[1],sys.argv[2]; keys=sys.argv[3].split(',')
mm=subprocess.run(['perf','script','-i',data,'--show-mmap-events'],capture_output=True,text=True).stdout
m=[l for l in mm.split('\n') if 'MMAP' in l and binary in l and 'r-xp' in l][0]
g=re.search(r'\[(0x[0-9a-f]+)\((0x[0-9a-f]+)\) @ (0x[0-9a-f]+)',m)
base=int(g.group(1),16)-int(g.group(3),16)
seg=[l.split() for l in subprocess.run(['readelf','-lW',binary],capture_output=True,text=True).stdout.split('\n') if l.strip().startswith('LOAD') and 'R E' in l][0]
base-=int(seg[2],16)-int(seg[1],16)
ips=subprocess.run(['perf','script','-i',data,'-F','ip'],capture_output=True,text=True).stdout.split()
cnt=collections.Counter(int(x,16) for x in ips); rows=list(cnt.items()); tot=sum(cnt.values())
out=subprocess.run(['addr2line','-e',binary,'-i','-f','-C','-a']+[hex(ip-base) for ip,c in rows],capture_output=True,text=True).stdout.split('\n')
blocks=[];chain=None
for l in out:
    if l.startswith('0x'):
        if chain is not None: blocks.append(chain)
        chain=[]
    elif l: chain.append(l)
blocks.append(chain)
res=collections.Counter()
for (ip,c),ch in zip(rows,blocks):
    names=[ch[k].split('<')[0].split('::')[-1] for k in range(0,len(ch),2)]
    hit=None
    for k in keys:  # first key (in the order given) in the chain
        if k in names: hit=k; break
    res[hit or 'other']+=c
for k in keys+['other']: print('%5.1f%% %s'%(100*res[k]/tot,k))
