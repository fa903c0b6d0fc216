"""Write rust/core/src/scalar_tables.rs: the tables of scalar::exp_core and scalar::ln_core
(docs/model.md section 7), computed in 60-digit decimal arithmetic and rounded to the nearest
double. Run: python3 scripts/gen_scalar_tables.py > rust/core/src/scalar_tables.rs
"""
from decimal import Decimal, getcontext
getcontext().prec = 60
def dbl(d):  # nearest double to a Decimal
    return float(d)  # Python's float(Decimal) rounds correctly
def r(x): return repr(x)
print("//! Tables of [`super::exp_core`] and [`super::ln_core`], written by")
print("//! `scripts/gen_scalar_tables.py` (60-digit decimal arithmetic, each entry the nearest double).")
print()
N=32
ln2 = Decimal(2).ln()
print("/// 2^(j/32), j = 0..32, rounded.")
print("pub(super) const EXP2_HI: [f64; 32] = [")
for j in range(N):
    t = (Decimal(j)/N*ln2).exp()
    hi = dbl(t); lo = dbl(t - Decimal(hi))
    print(f"    {r(hi)},")
print("];")
print("/// 2^(j/32) − EXP2_HI[j], rounded.")
print("pub(super) const EXP2_LO: [f64; 32] = [")
for j in range(N):
    t = (Decimal(j)/N*ln2).exp()
    hi = dbl(t); lo = dbl(t - Decimal(hi))
    print(f"    {r(lo)},")
print("];")
M=64
cs=[]; 
print("/// ln c_i, c_i = 1 + (i + ½)/64, rounded.")
print("pub(super) const LN_C_HI: [f64; 64] = [")
for i in range(M):
    c = 1 + (Decimal(i)+Decimal("0.5"))/M
    assert dbl(c) == float(c) and Decimal(float(c)) == c
    l = c.ln(); hi = dbl(l)
    print(f"    {r(hi)},")
print("];")
print("/// ln c_i − LN_C_HI[i], rounded.")
print("pub(super) const LN_C_LO: [f64; 64] = [")
for i in range(M):
    c = 1 + (Decimal(i)+Decimal("0.5"))/M
    l = c.ln(); hi = dbl(l); lo = dbl(l-Decimal(hi))
    print(f"    {r(lo)},")
print("];")
print("/// 1/c_i, rounded.")
print("pub(super) const INV_C: [f64; 64] = [")
for i in range(M):
    c = 1 + (Decimal(i)+Decimal("0.5"))/M
    print(f"    {r(dbl(1/c))},")
print("];")
