use std::sync::Arc;
use tacl_sim::config::RandomizationConfig;
use tacl_sim::*;
use tacl_terrain::HeightMap;
fn main() {
    let map = Arc::new(HeightMap::flat(161, 161, 0.05, [0.0, 0.0], 0.0));
    let mut cfg = EnvConfig::default();
    cfg.randomization = RandomizationConfig::off();
    cfg.episode.reset_joint_offset_rad = [0.0, 0.0];
    let mut env = VecEnv::new(cfg, &RobotSpec::go2(), map, 2, 1, 1).unwrap();
    let mut tasks = FixedTasks::new(vec![Task { id: 0, waypoints_m: vec![[2.0, 4.0], [7.5, 4.0]], level: None }]);
    env.reset(&mut tasks).unwrap();
    let a = vec![0.0f32; 24];
    for t in 0..500 {
        env.step(&a, &mut tasks).unwrap();
        if t % 50 == 0 || env.dones()[0] {
            let (p, q) = env.base_pose(0);
            println!("t {t} pos {:.3?} quat {:.3?} r {:.4} done {}", p, q, env.rewards()[0], env.dones()[0]);
        }
    }
    let o = &env.observations()[..53];
    println!("{:?}", o);
}
