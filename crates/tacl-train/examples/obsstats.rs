use rand::{Rng, SeedableRng};
fn main() {
    let mut cfg = tacl_train::TrainConfig::default();
    let args: Vec<String> = std::env::args().collect();
    let noise: f32 = args[1].parse().unwrap();
    let off: f64 = args[2].parse().unwrap();
    cfg.env.episode.reset_joint_offset_rad = [-off, off];
    cfg.env.randomization.com_offset_m = [-0.05, 0.05];
    let terrain = tacl_train::runner::load_terrain(&cfg).unwrap();
    let mut tasks = tacl_train::runner::default_tasks(&cfg, &terrain).unwrap();
    let mut env = tacl_sim::VecEnv::new(
        cfg.env.clone(),
        &tacl_sim::RobotSpec::go2(),
        terrain.map.clone(),
        64,
        2,
        1,
    )
    .unwrap();
    env.restart(1, tasks.as_mut()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let (mut n, mut fell, mut len) = (0, 0, 0.0);
    for _ in 0..500 {
        let a: Vec<f32> = (0..64 * 12)
            .map(|_| noise * (rng.random::<f32>() * 2.0 - 1.0) * 1.7)
            .collect();
        let before: Vec<_> = (0..64).map(|i| env.base_pose(i)).collect();
        env.step(&a, tasks.as_mut()).unwrap();
        for e in env.finished_episodes() {
            if e.fell && n < 3 {
                println!(
                    "env {} steps {} pose before {:?}",
                    e.env, e.steps, before[e.env]
                );
            }
        }
        for e in env.finished_episodes() {
            n += 1;
            fell += e.fell as usize;
            len += e.steps as f64 * 0.02;
        }
    }
    println!(
        "noise {noise} offset {off}: {n} episodes, {fell} falls, mean length {:.2} s",
        len / n.max(1) as f64
    );
}
