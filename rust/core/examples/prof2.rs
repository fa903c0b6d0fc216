use std::time::Instant;
use uwarm_core::ident::{paper_identification, RegressorWorkspace};
use num_dual::{Dual64, DualSVec64};
fn main() {
    let m = paper_identification(&uwarm_core::paper_model(), None, 0).unwrap();
    let kin = m.kinematics.clone();
    let q = [0.1, 0.5, -1.0, -1.0, -1.5, 0.2]; let v = [0.3, -0.2, 0.5, 0.4, -0.6, 0.7]; let a = [1.0; 6];
    let reps = 5000;
    macro_rules! bench { ($t:ty, $name:expr, $passes:expr, $mk:expr) => {{
        let mut ws = RegressorWorkspace::<$t>::new(&kin);
        let delta: Vec<$t> = m.delta().into_iter().map(<$t>::from).collect();
        let av: Vec<$t> = a.iter().map(|x| <$t>::from(*x)).collect();
        let vv: Vec<$t> = v.iter().map(|x| <$t>::from(*x)).collect();
        let qv: Vec<$t> = q.iter().enumerate().map(|(i, x)| $mk(*x, i)).collect();
        let t = Instant::now(); let mut s = 0.0;
        for _ in 0..reps { for _ in 0..$passes { let r = ws.torque(&kin, &delta, &qv, &vv, &av, true, true); s += r[0].re; } }
        println!("{} x{} passes: {:.2} us {}", $name, $passes, t.elapsed().as_secs_f64() / reps as f64 * 1e6, s != 0.0);
    }}}
    bench!(Dual64, "Dual64", 12, |x: f64, _i| Dual64::from(x).derivative());
    bench!(DualSVec64<6>, "DualSVec64<6>", 2, |x: f64, i| DualSVec64::<6>::from(x).derivative(i));
    bench!(DualSVec64<12>, "DualSVec64<12>", 1, |x: f64, i| DualSVec64::<12>::from(x).derivative(i));
    bench!(DualSVec64<4>, "DualSVec64<4>", 3, |x: f64, i| DualSVec64::<4>::from(x).derivative(i % 4));
}
