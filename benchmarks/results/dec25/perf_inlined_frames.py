"""Samples of a `perf record` by the chain of inlined functions they fall in (addr2line -i).

Usage: python perf_inlined_frames.py PERF_DATA BINARY DEPTH [TOP]
Counts each sample for the DEPTH frames of the project's code below its outermost one
(docs/performance.md, 25 Dec). The binary needs line tables
(CARGO_PROFILE_RELEASE_DEBUG=line-tables-only).
"""
import subprocess,collections,sys,re
data,binary,depth=sys.argv[1],sys.argv[2],int(sys.argv[3])
mm=subprocess.run(['perf','script','-i',data,'--show-mmap-events'],capture_output=True,text=True).stdout
m=[l for l in mm.split('\n') if 'MMAP' in l and binary in l and 'r-xp' in l][0]
g=re.search(r'\[(0x[0-9a-f]+)\((0x[0-9a-f]+)\) @ (0x[0-9a-f]+)',m)
base=int(g.group(1),16)-int(g.group(3),16)
# the executable segment's virtual address minus its file offset (readelf -l)
seg=[l.split() for l in subprocess.run(['readelf','-lW',binary],capture_output=True,text=True).stdout.split('\n') if l.strip().startswith('LOAD') and 'R E' in l][0]
base-=int(seg[2],16)-int(seg[1],16)
ips=subprocess.run(['perf','script','-i',data,'-F','ip'],capture_output=True,text=True).stdout.split()
cnt=collections.Counter(int(x,16) for x in ips)
rows=list(cnt.items()); tot=sum(cnt.values())
out=subprocess.run(['addr2line','-e',binary,'-i','-f','-C','-a']+[hex(ip-base) for ip,c in rows],capture_output=True,text=True).stdout.split('\n')
blocks=[];chain=None
for l in out:
    if l.startswith('0x'):
        if chain is not None: blocks.append(chain)
        chain=[]
    elif l: chain.append(l)
blocks.append(chain)
byf=collections.Counter()
for (ip,c),ch in zip(rows,blocks):
    pairs=[(ch[k].split('<')[0].split('::')[-1], ch[k+1].split('/')[-1]) for k in range(0,len(ch)-1,2)]
    # keep frames in our crate (kernel.rs, pack.rs, scalar.rs, friction.rs...)
    ours=[(f,l) for f,l in pairs if '/work/main' in ch[2*pairs.index((f,l))+1] ] if False else [(f,l) for (f,l),k in zip(pairs,range(0,len(ch)-1,2)) if '/work/main' in ch[k+1]]
    names=[f for f,l in ours][::-1]  # outer -> inner
    key=' > '.join(names[1:1+depth]) if len(names)>1 else (names[0] if names else '?')
    byf[key]+=c
for k,v in byf.most_common(int(sys.argv[4]) if len(sys.argv)>4 else 40): print('%5.1f%% %s'%(100*v/tot,k))
