"""A `perf record`'s samples by the functions they were inlined from (addr2line -i).

Usage:
  python perf_inline.py PERF_DATA BINARY share f1,f2,...
      each sample counts for the first of f1, f2, ... in its inline chain, or for "other"
      (docs/performance.md, 25 Dec: profile_fd.txt);
  python perf_inline.py PERF_DATA BINARY frames DEPTH [TOP]
      each sample counts for the DEPTH frames of the project's code below its outermost one
      (outermost first).
The binary needs line tables (CARGO_PROFILE_RELEASE_DEBUG=line-tables-only).
"""
import collections
import re
import subprocess
import sys


def chains(data, binary):
    """(samples, [(function, file:line), ...] innermost first) for each sampled address."""
    run = lambda *a: subprocess.run(list(a), capture_output=True, text=True).stdout
    mmap = [l for l in run('perf', 'script', '-i', data, '--show-mmap-events').split('\n') if 'MMAP' in l and binary in l and 'r-xp' in l][0]
    g = re.search(r'\[(0x[0-9a-f]+)\((0x[0-9a-f]+)\) @ (0x[0-9a-f]+)', mmap)
    base = int(g.group(1), 16) - int(g.group(3), 16)
    # The executable segment's virtual address minus its file offset (readelf -l).
    seg = [l.split() for l in run('readelf', '-lW', binary).split('\n') if l.strip().startswith('LOAD') and 'R E' in l][0]
    base -= int(seg[2], 16) - int(seg[1], 16)
    count = collections.Counter(int(x, 16) for x in run('perf', 'script', '-i', data, '-F', 'ip').split())
    rows = list(count.items())
    out = run('addr2line', '-e', binary, '-i', '-f', '-C', '-a', *[hex(ip - base) for ip, _ in rows]).split('\n')
    blocks, chain = [], None
    for line in out:
        if line.startswith('0x'):
            if chain is not None:
                blocks.append(chain)
            chain = []
        elif line:
            chain.append(line)
    blocks.append(chain)
    for (_, c), ch in zip(rows, blocks):
        yield c, [(ch[k].split('<')[0].split('::')[-1], ch[k + 1]) for k in range(0, len(ch) - 1, 2)]


def main():
    data, binary, mode = sys.argv[1:4]
    res, total = collections.Counter(), 0
    if mode == 'share':
        keys = sys.argv[4].split(',')
        for c, ch in chains(data, binary):
            names = [f for f, _ in ch]
            res[next((k for k in keys if k in names), 'other')] += c
            total += c
        for k in keys + ['other']:
            print('%5.1f%% %s' % (100 * res[k] / total, k))
    else:
        depth, top = int(sys.argv[4]), int(sys.argv[5]) if len(sys.argv) > 5 else 40
        for c, ch in chains(data, binary):
            # The project's own frames: not the toolchain's library, not a dependency's.
            names = [f for f, where in ch if not where.startswith('/rustc/') and '/registry/' not in where and where != '??:0'][::-1]
            res[' > '.join(names[1:1 + depth]) if len(names) > 1 else (names[0] if names else '?')] += c
            total += c
        for k, v in res.most_common(top):
            print('%5.1f%% %s' % (100 * v / total, k))


if __name__ == '__main__':
    main()
