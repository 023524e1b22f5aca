//! The CVAE evaluator's prediction on the CPU without libtorch: the hot path
//! of the sampler, which scores a few hundred thousand segments per update in
//! batches of a few thousand, where libtorch's per-operation copies and its
//! OpenMP threads (spinning beside rayon's) cost more than the arithmetic.
//!
//! The encoder's first layer is factorised by input part. The height patches
//! go through one matrix product each (`matrixmultiply`), read in place from
//! the batch. A mask is, by construction of the descriptors, a run of ones
//! followed by zeros (the rows within the segment's length, row-major), so its
//! product with the weights is a prefix sum of their columns, read from a
//! table; any other mask takes the exact per-cell sum. The yaw's sine and
//! cosine add two columns. Only the encoder's mean is computed (the evaluator
//! reads nothing else). The result equals the libtorch forward pass up to
//! floating-point rounding (tested).

use rayon::prelude::*;
use tacl_descriptors::DescriptorBatch;

/// Rows per rayon task: large enough for the matrix kernels, small enough to
/// spread a sampler iteration's batch over the threads.
const CHUNK: usize = 256;

/// The weights of the encoder's mean and of the evaluator, rearranged for the
/// factorised forward pass.
#[derive(Clone, Debug, Default)]
pub(crate) struct CpuForward {
    cells: usize,
    hidden: usize,
    latent: usize,
    eval_hidden: usize,
    /// First layer, height parts, `cells x hidden` each (transposed).
    w_hc: Vec<f32>,
    w_hp: Vec<f32>,
    /// Mask parts, `cells x hidden` each (transposed), for masks of any shape.
    w_mc: Vec<f32>,
    w_mp: Vec<f32>,
    /// Prefix sums of the mask parts' rows: row `k` is the product of a mask
    /// whose first `k` cells are 1 and the rest 0; `(cells + 1) x hidden`.
    /// The current mask's table includes the first layer's bias.
    t_mc: Vec<f32>,
    t_mp: Vec<f32>,
    /// Yaw columns and the first layer's bias, `hidden` each.
    w_sin: Vec<f32>,
    w_cos: Vec<f32>,
    b0: Vec<f32>,
    /// Second layer, mean rows only, `hidden x latent` (transposed).
    w_mu: Vec<f32>,
    b_mu: Vec<f32>,
    /// Evaluator, `latent x eval_hidden` (transposed), and its output row.
    w_e0: Vec<f32>,
    b_e0: Vec<f32>,
    w_e1: Vec<f32>,
    b_e1: f32,
}

/// `out[k x n] (+)= a[k x m] * b[m x n]`, all row-major.
fn gemm(k: usize, m: usize, n: usize, a: &[f32], b: &[f32], beta: f32, out: &mut [f32]) {
    debug_assert!(a.len() >= k * m && b.len() >= m * n && out.len() >= k * n);
    // SAFETY: the slices hold at least the extents given, with the strides of
    // dense row-major matrices.
    unsafe {
        matrixmultiply::sgemm(
            k,
            m,
            n,
            1.0,
            a.as_ptr(),
            m as isize,
            1,
            b.as_ptr(),
            n as isize,
            1,
            beta,
            out.as_mut_ptr(),
            n as isize,
            1,
        );
    }
}

/// `exp(x)` for `x <= 0` with a relative error below 2e-7, written so that
/// a loop over it vectorises (the libm call does not, and it was the largest
/// single cost of the prediction): `x = n ln 2 + r` with `|r| <= ln 2 / 2`,
/// a degree-6 Taylor polynomial for `e^r`, `2^n` from the exponent bits.
#[inline(always)]
fn exp_neg(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split so that `n * LN2_HI` is exact for the n that occur.
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    // Adding and removing 1.5 * 2^23 rounds to the nearest integer.
    const ROUND: f32 = 12_582_912.0;
    let x = x.max(-87.0);
    let t = x * LOG2E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0))))));
    // n as an integer is the difference of the bit patterns (the sum sits in
    // ROUND's binade, one unit in the last place per integer).
    let n_i = t.to_bits() as i32 - ROUND.to_bits() as i32;
    p * f32::from_bits(((n_i + 127) as u32) << 23)
}

/// ELU with alpha 1 (libtorch's `elu()`), branch-free.
#[inline(always)]
fn elu(x: f32) -> f32 {
    if x > 0.0 {
        x
    } else {
        exp_neg(x.min(0.0)) - 1.0
    }
}

/// The length of a mask's leading run of ones when the rest is zero
/// (branch-free, so that it vectorises).
#[inline(always)]
fn prefix_len(m: &[f32]) -> Option<usize> {
    let ones = m.iter().fold(0u32, |a, &v| a + u32::from(v == 1.0)) as usize;
    let (head, tail) = m.split_at(ones);
    let bad = head.iter().fold(0u32, |a, &v| a | u32::from(v != 1.0))
        | tail.iter().fold(0u32, |a, &v| a | u32::from(v != 0.0));
    (bad == 0).then_some(ones)
}

/// The mask part of the first layer plus `base`: a row of the prefix table
/// when the mask is a prefix of ones, else the per-cell sum written to `tmp`.
#[inline(always)]
fn mask_row<'a>(
    m: &[f32],
    table: &'a [f32],
    w_t: &[f32],
    base: &[f32],
    h: usize,
    tmp: &'a mut Vec<f32>,
) -> &'a [f32] {
    match prefix_len(m) {
        Some(k) => &table[k * h..(k + 1) * h],
        None => {
            tmp.clear();
            tmp.extend_from_slice(base);
            for (c, &v) in m.iter().enumerate() {
                if v != 0.0 {
                    for (p, w) in tmp.iter_mut().zip(&w_t[c * h..(c + 1) * h]) {
                        *p += v * w;
                    }
                }
            }
            tmp
        }
    }
}

/// Failure probabilities of segments `from..from + out.len()` of `b`.
/// Compiled for AVX2 and FMA too, chosen at run time (the element-wise parts
/// vectorise; the matrix products pick their own kernels).
#[multiversion::multiversion(targets("x86_64+avx2+fma"))]
fn chunk(f: &CpuForward, b: &DescriptorBatch, from: usize, out: &mut [f32], s: &mut Scratch) {
    let (c, h, z, eh) = (f.cells, f.hidden, f.latent, f.eval_hidden);
    let k = out.len();
    s.pre.resize(k * h, 0.0);
    s.mu.resize(k * z, 0.0);
    s.e.resize(k * eh, 0.0);
    s.zero.resize(h, 0.0);
    gemm(
        k,
        c,
        h,
        &b.h_c[from * c..(from + k) * c],
        &f.w_hc,
        0.0,
        &mut s.pre,
    );
    // Previous patches repeat in runs (the greedy start scores many
    // candidates after one chosen segment) or are flat (a first segment):
    // when that saves much, each distinct one is projected once; otherwise
    // (the MH moves' batches) all are, in place.
    s.which.clear();
    s.sources.clear();
    for i in 0..k {
        let row = &b.h_p[(from + i) * c..(from + i + 1) * c];
        let same = i > 0 && row == &b.h_p[(from + i - 1) * c..(from + i) * c];
        s.which.push(if same {
            s.which[i - 1]
        } else if row.iter().all(|&v| v == 0.0) {
            usize::MAX
        } else {
            s.sources.push(from + i);
            s.sources.len() - 1
        });
    }
    let dedupe = 2 * s.sources.len() <= k;
    if dedupe {
        s.distinct.clear();
        for &g in &s.sources {
            s.distinct.extend_from_slice(&b.h_p[g * c..(g + 1) * c]);
        }
        s.proj.resize(s.sources.len() * h, 0.0);
        gemm(
            s.sources.len(),
            c,
            h,
            &s.distinct,
            &f.w_hp,
            0.0,
            &mut s.proj,
        );
    } else {
        gemm(
            k,
            c,
            h,
            &b.h_p[from * c..(from + k) * c],
            &f.w_hp,
            1.0,
            &mut s.pre,
        );
    }
    let (mut tmp_c, mut tmp_p) = (std::mem::take(&mut s.tmp_c), std::mem::take(&mut s.tmp_p));
    for i in 0..k {
        let g = from + i;
        let pre = &mut s.pre[i * h..(i + 1) * h];
        let proj = match s.which[i] {
            j if dedupe && j != usize::MAX => &s.proj[j * h..(j + 1) * h],
            _ => &s.zero[..],
        };
        // The bias rides in the current mask's table, the yaw beside it.
        let tc = mask_row(
            &b.m_c[g * c..(g + 1) * c],
            &f.t_mc,
            &f.w_mc,
            &f.b0,
            h,
            &mut tmp_c,
        );
        let tp = mask_row(
            &b.m_p[g * c..(g + 1) * c],
            &f.t_mp,
            &f.w_mp,
            &s.zero,
            h,
            &mut tmp_p,
        );
        let (sn, cs) = b.yaw[g].sin_cos();
        for (j, p) in pre.iter_mut().enumerate() {
            *p = elu(*p + proj[j] + tc[j] + tp[j] + sn * f.w_sin[j] + cs * f.w_cos[j]);
        }
    }
    (s.tmp_c, s.tmp_p) = (tmp_c, tmp_p);
    gemm(k, h, z, &s.pre, &f.w_mu, 0.0, &mut s.mu);
    for i in 0..k {
        for (m, b) in s.mu[i * z..(i + 1) * z].iter_mut().zip(&f.b_mu) {
            *m += b;
        }
    }
    gemm(k, z, eh, &s.mu, &f.w_e0, 0.0, &mut s.e);
    for (i, o) in out.iter_mut().enumerate() {
        let e = &s.e[i * eh..(i + 1) * eh];
        let mut logit = f.b_e1;
        for ((&x, &b), &w) in e.iter().zip(&f.b_e0).zip(&f.w_e1) {
            logit += elu(x + b) * w;
        }
        *o = 1.0 / (1.0 + (-logit).exp());
    }
}

/// Transposes a row-major `rows x cols` block of `w` (row stride `stride`,
/// starting at column `from`) into `cols x rows`.
fn transposed(w: &[f32], rows: usize, stride: usize, from: usize, cols: usize) -> Vec<f32> {
    let mut t = vec![0.0; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            t[c * rows + r] = w[r * stride + from + c];
        }
    }
    t
}

fn prefix_table(w_t: &[f32], base: &[f32], cells: usize, hidden: usize) -> Vec<f32> {
    let mut t = base.repeat(cells + 1);
    for k in 0..cells {
        for j in 0..hidden {
            t[(k + 1) * hidden + j] = t[k * hidden + j] + w_t[k * hidden + j];
        }
    }
    t
}

/// Weights of one linear layer: `out x in` row-major and `out` biases.
pub(crate) struct Linear<'a> {
    pub weight: &'a [f32],
    pub bias: &'a [f32],
}

impl CpuForward {
    /// Rearranges the encoder's first layer (`hidden x (4 cells + 2)`), its
    /// second (`2 latent x hidden`, mean rows first) and the evaluator's two
    /// layers (`eval_hidden x latent`, `1 x eval_hidden`).
    pub(crate) fn new(cells: usize, enc0: Linear, enc1: Linear, e0: Linear, e1: Linear) -> Self {
        let hidden = enc0.bias.len();
        let latent = enc1.bias.len() / 2;
        let eval_hidden = e0.bias.len();
        let stride = 4 * cells + 2;
        assert_eq!(enc0.weight.len(), hidden * stride, "enc0 shape");
        assert_eq!(enc1.weight.len(), 2 * latent * hidden, "enc1 shape");
        assert_eq!(e0.weight.len(), eval_hidden * latent, "evaluator 0 shape");
        assert_eq!(e1.weight.len(), eval_hidden, "evaluator 1 shape");
        let w_hc = transposed(enc0.weight, hidden, stride, 0, cells);
        let w_mc = transposed(enc0.weight, hidden, stride, cells, cells);
        let w_hp = transposed(enc0.weight, hidden, stride, 2 * cells, cells);
        let w_mp = transposed(enc0.weight, hidden, stride, 3 * cells, cells);
        let col = |c: usize| (0..hidden).map(|j| enc0.weight[j * stride + c]).collect();
        Self {
            cells,
            hidden,
            latent,
            eval_hidden,
            t_mc: prefix_table(&w_mc, enc0.bias, cells, hidden),
            t_mp: prefix_table(&w_mp, &vec![0.0; hidden], cells, hidden),
            w_hc,
            w_hp,
            w_mc,
            w_mp,
            w_sin: col(4 * cells),
            w_cos: col(4 * cells + 1),
            b0: enc0.bias.to_vec(),
            w_mu: transposed(enc1.weight, latent, hidden, 0, hidden),
            b_mu: enc1.bias[..latent].to_vec(),
            w_e0: transposed(e0.weight, eval_hidden, latent, 0, latent),
            b_e0: e0.bias.to_vec(),
            w_e1: e1.weight.to_vec(),
            b_e1: e1.bias[0],
        }
    }

    /// Failure probabilities of every segment of `b`, in parallel over chunks.
    pub(crate) fn predict(&self, b: &DescriptorBatch) -> Vec<f32> {
        assert_eq!(b.cells, self.cells, "descriptor cells");
        let mut out = vec![0.0; b.len];
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(i, o)| {
            SCRATCH.with_borrow_mut(|s| chunk(self, b, i * CHUNK, o, s));
        });
        out
    }
}

thread_local! {
    /// Each thread's buffers, kept between calls: rayon's per-task
    /// initialisation would allocate (and fault in) them for every chunk.
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// Per-thread buffers of [`chunk`].
#[derive(Default)]
struct Scratch {
    pre: Vec<f32>,
    /// Per row, its previous patch among `sources` (`usize::MAX`: flat).
    which: Vec<usize>,
    /// The batch rows of the distinct previous patches.
    sources: Vec<usize>,
    distinct: Vec<f32>,
    proj: Vec<f32>,
    /// A row of zeros; mask rows of masks that are not prefixes.
    zero: Vec<f32>,
    tmp_c: Vec<f32>,
    tmp_p: Vec<f32>,
    mu: Vec<f32>,
    e: Vec<f32>,
}
