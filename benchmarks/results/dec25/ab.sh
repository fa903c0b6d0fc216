#!/bin/bash
# Alternate step_parts builds round by round and print each one's best and mean time.
# Usage: ab.sh "STEP_PARTS ARGS" ROUNDS BINARY... (docs/performance.md, 25 Dec)
# usage: ab.sh "args" rounds bin1 bin2 ...
args=$1; rounds=$2; shift 2
for r in $(seq $rounds); do for b in "$@"; do echo "$b $(STEP_PARTS_ITERS=${ITERS:-50000} $b $args 2>&1 | grep -oE '[0-9.]+ ns' | head -1)"; done; done | awk '{v=$2+0; if(!($1 in mn)||v<mn[$1])mn[$1]=v; s[$1]+=v; c[$1]++; a[$1]=a[$1]" "v} END{for(k in mn) printf "%s min %.1f mean %.1f :%s\n",k,mn[k],s[k]/c[k],a[k]}'
