"""Write rust/core/src/scalar_tables.rs: the tables of scalar::exp_core and scalar::ln_core
(docs/model.md section 7), computed in 60-digit decimal arithmetic and rounded to the nearest
double. Run: python3 scripts/gen_scalar_tables.py > rust/core/src/scalar_tables.rs
"""
from decimal import Decimal, getcontext

getcontext().prec = 60


def dbl(d: Decimal) -> float:
    """The nearest double to d (Python's float(Decimal) rounds correctly)."""
    return float(d)


def split(x: Decimal) -> tuple[float, float]:
    """x as hi + lo: hi the nearest double, lo the nearest double to the remainder."""
    hi = dbl(x)
    return hi, dbl(x - Decimal(hi))


def table(name: str, doc: str, values: list[float]) -> None:
    print(f"/// {doc}")
    print(f"pub(super) const {name}: [f64; {len(values)}] = [")
    for v in values:
        print(f"    {v!r},")
    print("];")


print("//! Tables of [`super::exp_core`] and [`super::ln_core`], written by")
print("//! `scripts/gen_scalar_tables.py` (60-digit decimal arithmetic, each entry the nearest double).")
print()
N, M = 32, 64
ln2 = Decimal(2).ln()
exp2 = [split((Decimal(j) / N * ln2).exp()) for j in range(N)]
table("EXP2_HI", "2^(j/32), j = 0..32, rounded.", [hi for hi, _ in exp2])
table("EXP2_LO", "2^(j/32) − EXP2_HI[j], rounded.", [lo for _, lo in exp2])
cs = [1 + (Decimal(i) + Decimal("0.5")) / M for i in range(M)]
assert all(Decimal(float(c)) == c for c in cs)  # every c_i is a double exactly
ln_c = [split(c.ln()) for c in cs]
table("LN_C_HI", "ln c_i, c_i = 1 + (i + ½)/64, rounded.", [hi for hi, _ in ln_c])
table("LN_C_LO", "ln c_i − LN_C_HI[i], rounded.", [lo for _, lo in ln_c])
table("INV_C", "1/c_i, rounded.", [dbl(1 / c) for c in cs])
