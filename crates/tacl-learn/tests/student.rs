//! The depth student's encoder: its shapes and size against the reference,
//! the GRU state carried across steps and reset at episode ends, the yaw
//! columns hidden from it, and the DAgger loss falling on a fixed batch.

use tacl_learn::student::{DepthEncoder, StudentConfig, dagger_loss, parameter_count};
use tacl_learn::tch::{self, Device, Kind, Tensor, nn, nn::OptimizerConfig};

fn encoder(vs: &nn::VarStore) -> DepthEncoder {
    DepthEncoder::new(&vs.root(), StudentConfig::default(), 53).unwrap()
}

#[test]
fn shapes_and_size_are_the_references() {
    tch::manual_seed(1);
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = encoder(&vs);
    let n = 5;
    let depth = Tensor::rand([n, 58, 87], (Kind::Float, Device::Cpu)) - 0.5;
    let prop = Tensor::randn([n, 53], (Kind::Float, Device::Cpu));
    let (out, state) = enc.step(&depth, &prop, &enc.zero_state(n));
    assert_eq!(out.latent.size(), [n, 32]);
    assert_eq!(out.yaw.size(), [n, 2]);
    assert_eq!(state.size(), [1, n, 512]);
    assert!(out.yaw.abs().max().double_value(&[]) < 1.5);
    // conv1, conv2, 62400 -> 128 -> 32, (32 + 53) -> 128 -> 32, GRU 32 -> 512,
    // 512 -> 34: the reference's 8.88 M parameters.
    let gru = 3 * (512 * 32 + 512 * 512 + 2 * 512);
    let want = (32 * 25 + 32)
        + (64 * 32 * 9 + 64)
        + (62400 * 128 + 128)
        + (128 * 32 + 32)
        + (85 * 128 + 128)
        + (128 * 32 + 32)
        + gru
        + (512 * 34 + 34);
    assert_eq!(parameter_count(&vs), want);
}

#[test]
fn the_state_carries_across_steps_and_resets_where_episodes_end() {
    tch::manual_seed(2);
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = encoder(&vs);
    let n = 3;
    let depth = Tensor::rand([n, 58, 87], (Kind::Float, Device::Cpu)) - 0.5;
    let prop = Tensor::randn([n, 53], (Kind::Float, Device::Cpu));
    let s0 = enc.zero_state(n);
    let (a, s1) = enc.step(&depth, &prop, &s0);
    let (b, s2) = enc.step(&depth, &prop, &s1);
    // Same inputs, another state: another output.
    assert!((&a.latent - &b.latent).abs().max().double_value(&[]) > 1e-4);
    // Environment 1's episode ended: its row starts over, the others go on.
    let done = Tensor::from_slice(&[false, true, false]);
    let reset = DepthEncoder::reset_where(&s2, &done);
    let (c, _) = enc.step(&depth, &prop, &reset);
    let (d, _) = enc.step(&depth, &prop, &s2);
    let row = |t: &Tensor, i: i64| t.get(i);
    assert!(
        (row(&c.latent, 1) - row(&a.latent, 1))
            .abs()
            .max()
            .double_value(&[])
            < 1e-6
    );
    for i in [0, 2] {
        assert!(
            (row(&c.latent, i) - row(&d.latent, i))
                .abs()
                .max()
                .double_value(&[])
                < 1e-6
        );
    }
}

#[test]
fn the_true_yaw_columns_are_hidden_from_the_encoder() {
    tch::manual_seed(3);
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = encoder(&vs);
    let depth = Tensor::rand([2, 58, 87], (Kind::Float, Device::Cpu));
    let prop = Tensor::randn([2, 53], (Kind::Float, Device::Cpu));
    let other = prop.copy();
    let _ = other.narrow(1, 6, 2).fill_(9.0);
    let s = enc.zero_state(2);
    let (a, _) = enc.step(&depth, &prop, &s);
    let (b, _) = enc.step(&depth, &other, &s);
    assert!((a.yaw - b.yaw).abs().max().double_value(&[]) < 1e-7);
    // Another column does reach it.
    let _ = other.narrow(1, 10, 1).fill_(9.0);
    let (c, _) = enc.step(&depth, &other, &s);
    assert!((a.latent - c.latent).abs().max().double_value(&[]) > 1e-6);
}

#[test]
fn dagger_loss_falls_on_a_fixed_batch() {
    tch::manual_seed(4);
    let vs = nn::VarStore::new(Device::Cpu);
    let enc = encoder(&vs);
    let head = nn::linear(vs.root() / "actor", 32 + 53, 12, Default::default());
    let n = 16;
    let depth = Tensor::rand([n, 58, 87], (Kind::Float, Device::Cpu)) - 0.5;
    let prop = Tensor::randn([n, 53], (Kind::Float, Device::Cpu));
    // A "teacher" the student can match: actions from the image's mean depth
    // and the proprioception; yaw targets from the image's left-right contrast.
    let teacher = (prop.narrow(1, 0, 12) * 0.3
        + depth
            .mean_dim(&[1i64, 2][..], true, Kind::Float)
            .view([-1, 1]))
    .detach();
    let halves = depth
        .narrow(2, 0, 43)
        .mean_dim(&[1i64, 2][..], false, Kind::Float)
        - depth
            .narrow(2, 44, 43)
            .mean_dim(&[1i64, 2][..], false, Kind::Float);
    let yaw_target = Tensor::stack(&[&halves * 5.0, &halves * -5.0], 1).detach();
    let mut opt = nn::Adam::default().build(&vs, 1e-3).unwrap();
    let loss_of = || {
        let (out, _) = enc.step(&depth, &prop, &enc.zero_state(n));
        let act = tch::nn::Module::forward(&head, &Tensor::cat(&[&out.latent, &prop], 1));
        dagger_loss(&act, &teacher, &out.yaw, &yaw_target)
    };
    let first = loss_of().double_value(&[]);
    for _ in 0..60 {
        let l = loss_of();
        opt.backward_step(&l);
    }
    let last = loss_of().double_value(&[]);
    assert!(last < 0.5 * first, "loss {first} -> {last}");
}
