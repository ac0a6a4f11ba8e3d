use straightedge::robot::{ParamSet, preset::kr15_2};
use straightedge::synth::campaign::*;
use straightedge::synth::paper::ASSIGNED;
fn main() {
    let robot = kr15_2();
    let set = ParamSet::geometric(&robot);
    for scale in [1.0, 0.1] {
        let e: Vec<f64> = ASSIGNED.iter().map(|x| x * scale).collect();
        let act = actual_robot(&robot, &set, &e).unwrap();
        for d in [paper_design(), rich_design()] {
            for l in &d.lines {
                let t = std::time::Instant::now();
                let qs = match line_joints(&robot, l) {
                    Ok(q) => q,
                    Err(err) => {
                        println!("{} {}: {err}", d.name, l.name);
                        continue;
                    }
                };
                let p0 = act.tool_pose(&qs[0]).unwrap();
                let n0 = robot.tool_pose(&qs[0]).unwrap();
                let mut maxdz: f64 = 0.0;
                let mut maxstep = [0.0f64; 3];
                for k in 1..qs.len() {
                    let a = act.tool_pose(&qs[k]).unwrap();
                    let b = act.tool_pose(&qs[k - 1]).unwrap();
                    let na = robot.tool_pose(&qs[k]).unwrap();
                    let nb = robot.tool_pose(&qs[k - 1]).unwrap();
                    let err = (a.p - b.p) - (na.p - nb.p);
                    for c in 0..3 {
                        maxstep[c] = maxstep[c].max(err[c].abs() * 1e6);
                    }
                    maxdz = maxdz.max(((a.p.z - p0.p.z) - (na.p.z - n0.p.z)).abs());
                }
                println!(
                    "scale {scale} {} {}: q0 {:?} max z drift {:.1} µm, max step err {:.2?} µm ({:?})",
                    d.name,
                    l.name,
                    qs[0]
                        .iter()
                        .map(|x| (x.to_degrees() * 10.0).round() / 10.0)
                        .collect::<Vec<_>>(),
                    maxdz * 1e6,
                    maxstep,
                    t.elapsed()
                );
            }
        }
    }
}
