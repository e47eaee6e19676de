//! QMIX's monotonic mixing network (Rashid et al., ICML 2018, section 4 and Fig. 2; the layout
//! of PyMARL's `QMixer` with one-layer hypernetworks): the agents' chosen values `Q_k` are
//! mixed into the team's `Q_tot` by weights that hypernetworks compute from the global state
//! `s`, made non-negative by an absolute value, so `∂Q_tot/∂Q_k ≥ 0` (eq. 5 of the paper):
//!
//! ```text
//! W1 = |A1 s + a1|   (n x E)        b1 = B1 s + c1   (E)
//! h  = elu(Qᵀ W1 + b1)               (E)
//! W2 = |A2 s + a2|   (E)            b2 = V2 relu(V1 s + v1) + v2   (1)
//! Q_tot = hᵀ W2 + b2
//! ```
//!
//! Forward and backward are written out for a minibatch (the sizes are tiny: E = 32, a
//! state of tens of values), checked against finite differences. Parameters live in one
//! flat vector, so Adam, the target copy and checkpoints treat the mixer as they treat a
//! network: `[A1 | a1 | B1 | c1 | A2 | a2 | V1 | v1 | V2 | v2]`, each matrix row-major with
//! one row per output.

/// The mixer's sizes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MixerShape {
    /// Agents `n` whose values are mixed.
    pub agents: usize,
    /// Length of the global state `s`.
    pub state: usize,
    /// The mixing embedding `E` (32 in QMIX's and PyMARL's experiments).
    pub embed: usize,
}

/// Offsets of each part of the flat parameter vector.
#[derive(Debug, Clone, Copy)]
struct Layout {
    a1: usize,
    a1_bias: usize,
    b1: usize,
    b1_bias: usize,
    a2: usize,
    a2_bias: usize,
    v1: usize,
    v1_bias: usize,
    v2: usize,
    v2_bias: usize,
    len: usize,
}

impl MixerShape {
    fn layout(self) -> Layout {
        let (n, s, e) = (self.agents, self.state, self.embed);
        let a1 = 0;
        let a1_bias = a1 + n * e * s;
        let b1 = a1_bias + n * e;
        let b1_bias = b1 + e * s;
        let a2 = b1_bias + e;
        let a2_bias = a2 + e * s;
        let v1 = a2_bias + e;
        let v1_bias = v1 + e * s;
        let v2 = v1_bias + e;
        let v2_bias = v2 + e;
        Layout {
            a1,
            a1_bias,
            b1,
            b1_bias,
            a2,
            a2_bias,
            v1,
            v1_bias,
            v2,
            v2_bias,
            len: v2_bias + 1,
        }
    }

    /// Number of parameters.
    pub fn parameter_count(self) -> usize {
        self.layout().len
    }
}

/// `y = W x + b` for `W` with `out` rows of `x.len()` values: one row at a time, the
/// reference [`affine_lanes`] is checked against.
#[cfg(test)]
fn affine(w: &[f32], b: &[f32], x: &[f32], y: &mut [f32]) {
    let n = x.len();
    for (j, y) in y.iter_mut().enumerate() {
        let row = &w[j * n..(j + 1) * n];
        *y = b[j] + row.iter().zip(x).map(|(w, x)| w * x).sum::<f32>();
    }
}

/// Rows of a minibatch whose hypernetworks [`affine_lanes`] computes at once.
const LANES: usize = 8;

/// [`affine`] for [`LANES`] rows at once, their states transposed (`st[x][r]` is value `x`
/// of row `r`); `put(j, y)` receives output `j` of every row. Each row's sum is taken in
/// `affine`'s order (from -0.0, as `Sum` starts, term by term, then the bias added), so the
/// bits are the same; but the rows run side by side in vector lanes instead of one chain of
/// dependent additions per output.
fn affine_lanes(
    w: &[f32],
    b: &[f32],
    st: &[[f32; LANES]],
    mut put: impl FnMut(usize, &[f32; LANES]),
) {
    let n = st.len();
    for (j, &bj) in b.iter().enumerate() {
        let mut acc = [-0.0f32; LANES];
        for (&wjx, sx) in w[j * n..(j + 1) * n].iter().zip(st) {
            for (a, &x) in acc.iter_mut().zip(sx) {
                *a += wjx * x;
            }
        }
        for a in &mut acc {
            *a += bj;
        }
        put(j, &acc);
    }
}

/// Adds `dy ⊗ x` into `dw` and `dy` into `db`.
fn affine_grad(dy: &[f32], x: &[f32], dw: &mut [f32], db: &mut [f32]) {
    let n = x.len();
    for (j, &g) in dy.iter().enumerate() {
        db[j] += g;
        for (dw, &x) in dw[j * n..(j + 1) * n].iter_mut().zip(x) {
            *dw += g * x;
        }
    }
}

fn elu(x: f32) -> f32 {
    if x > 0.0 { x } else { x.exp_m1() }
}

/// The activations of one row's forward pass, kept for its backward pass.
#[derive(Debug, Clone, Default)]
struct RowCache {
    /// `A1 s + a1` and `A2 s + a2`, before the absolute value.
    raw_w1: Vec<f32>,
    raw_w2: Vec<f32>,
    /// `Qᵀ W1 + b1` before the elu, and after.
    pre: Vec<f32>,
    hidden: Vec<f32>,
    /// `V1 s + v1` before the relu.
    pre_v: Vec<f32>,
    b1: Vec<f32>,
}

impl RowCache {
    fn sized(shape: MixerShape) -> Self {
        let (n, e) = (shape.agents, shape.embed);
        Self {
            raw_w1: vec![0.0; n * e],
            raw_w2: vec![0.0; e],
            pre: vec![0.0; e],
            hidden: vec![0.0; e],
            pre_v: vec![0.0; e],
            b1: vec![0.0; e],
        }
    }
}

/// The mixing network: its parameters and the buffers of a minibatch's passes (sized once).
#[derive(Debug, Clone)]
pub struct Mixer {
    shape: MixerShape,
    params: Vec<f32>,
    cache: Vec<RowCache>,
    /// [`LANES`] rows' states, transposed for [`affine_lanes`].
    states_t: Vec<[f32; LANES]>,
    relu: Vec<f32>,
    d_raw_w1: Vec<f32>,
    d_raw_w2: Vec<f32>,
    d_pre: Vec<f32>,
    d_pre_v: Vec<f32>,
}

impl PartialEq for Mixer {
    fn eq(&self, other: &Self) -> bool {
        self.shape == other.shape && self.params == other.params
    }
}

impl Mixer {
    /// A mixer initialised as PyTorch's `nn.Linear` layers are (uniform within
    /// `±1/sqrt(fan_in)`), with room for minibatches of `batch` rows.
    pub fn new(shape: MixerShape, batch: usize, rng: &mut (impl rand::Rng + ?Sized)) -> Self {
        let l = shape.layout();
        let mut params = vec![0.0f32; l.len];
        let bound_s = 1.0 / (shape.state as f64).sqrt();
        let bound_e = 1.0 / (shape.embed as f64).sqrt();
        for (k, p) in params.iter_mut().enumerate() {
            let bound = if k >= l.v2 { bound_e } else { bound_s };
            *p = crate::uniform(rng, -bound, bound) as f32;
        }
        Self::with_params(shape, batch, params)
    }

    fn with_params(shape: MixerShape, batch: usize, params: Vec<f32>) -> Self {
        let e = shape.embed;
        Self {
            shape,
            params,
            cache: (0..batch.max(1)).map(|_| RowCache::sized(shape)).collect(),
            states_t: vec![[0.0; LANES]; shape.state],
            relu: vec![0.0; e],
            d_raw_w1: vec![0.0; shape.agents * e],
            d_raw_w2: vec![0.0; e],
            d_pre: vec![0.0; e],
            d_pre_v: vec![0.0; e],
        }
    }

    /// The sizes.
    pub fn shape(&self) -> MixerShape {
        self.shape
    }

    /// The parameters, `[A1 | a1 | B1 | c1 | A2 | a2 | V1 | v1 | V2 | v2]`.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The parameters, mutable (Adam's step, loading a checkpoint).
    pub fn params_mut(&mut self) -> &mut [f32] {
        &mut self.params
    }

    /// Copies another mixer's parameters (the target network's sync).
    pub fn copy_from(&mut self, other: &Mixer) {
        self.params.copy_from_slice(&other.params);
    }

    /// `Q_tot` of each row: `q` holds `batch x n` agent values, `states` `batch x S`. Keeps
    /// what [`Mixer::backward`] needs.
    pub fn forward(&mut self, q: &[f32], states: &[f32], batch: usize, q_tot: &mut [f32]) {
        let MixerShape {
            agents: n,
            state: s_len,
            embed: e,
        } = self.shape;
        let l = self.shape.layout();
        let Self {
            params: p,
            cache,
            states_t,
            ..
        } = self;
        // The hypernetworks, LANES rows at a time: W1, b1, W2 and V1's layer of each row.
        for (chunk, rows) in cache[..batch].chunks_mut(LANES).enumerate() {
            let first = chunk * LANES;
            for (x, lanes) in states_t.iter_mut().enumerate() {
                for (r, v) in lanes.iter_mut().enumerate() {
                    *v = if r < rows.len() {
                        states[(first + r) * s_len + x]
                    } else {
                        0.0
                    };
                }
            }
            let parts = [
                (l.a1, l.a1_bias, l.b1),
                (l.b1, l.b1_bias, l.a2),
                (l.a2, l.a2_bias, l.v1),
                (l.v1, l.v1_bias, l.v2),
            ];
            for (part, (w, bias, end)) in parts.into_iter().enumerate() {
                affine_lanes(&p[w..bias], &p[bias..end], states_t, |j, y| {
                    for (c, &v) in rows.iter_mut().zip(y) {
                        let out = match part {
                            0 => &mut c.raw_w1,
                            1 => &mut c.b1,
                            2 => &mut c.raw_w2,
                            _ => &mut c.pre_v,
                        };
                        out[j] = v;
                    }
                });
            }
        }
        for i in 0..batch {
            let qi = &q[i * n..(i + 1) * n];
            let c = &mut cache[i];
            for j in 0..e {
                // Σ_k Q_k |W1[k, j]|: W1's row k is agent k's weights over the embedding.
                let mut z = c.b1[j];
                for (k, &qk) in qi.iter().enumerate() {
                    z += qk * c.raw_w1[k * e + j].abs();
                }
                c.pre[j] = z;
                c.hidden[j] = elu(z);
            }
            let mut total = p[l.v2_bias];
            for j in 0..e {
                total += c.hidden[j] * c.raw_w2[j].abs();
                total += p[l.v2 + j] * c.pre_v[j].max(0.0);
            }
            q_tot[i] = total;
        }
    }

    /// The backward pass of the last [`Mixer::forward`] for `dL/dQ_tot` per row `d_tot`:
    /// writes `dL/dQ_k` into `dq` (`batch x n`) and the parameter gradient into `grads`
    /// (overwritten).
    pub fn backward(
        &mut self,
        q: &[f32],
        states: &[f32],
        batch: usize,
        d_tot: &[f32],
        dq: &mut [f32],
        grads: &mut [f32],
    ) {
        let MixerShape {
            agents: n,
            state: s_len,
            embed: e,
        } = self.shape;
        let l = self.shape.layout();
        grads.fill(0.0);
        let (ga1, rest) = grads.split_at_mut(l.a1_bias);
        let (ga1_bias, rest) = rest.split_at_mut(l.b1 - l.a1_bias);
        let (gb1, rest) = rest.split_at_mut(l.b1_bias - l.b1);
        let (gb1_bias, rest) = rest.split_at_mut(l.a2 - l.b1_bias);
        let (ga2, rest) = rest.split_at_mut(l.a2_bias - l.a2);
        let (ga2_bias, rest) = rest.split_at_mut(l.v1 - l.a2_bias);
        let (gv1, rest) = rest.split_at_mut(l.v1_bias - l.v1);
        let (gv1_bias, rest) = rest.split_at_mut(l.v2 - l.v1_bias);
        let (gv2, gv2_bias) = rest.split_at_mut(l.v2_bias - l.v2);
        let v2 = &self.params[l.v2..l.v2_bias];
        for i in 0..batch {
            let s = &states[i * s_len..(i + 1) * s_len];
            let qi = &q[i * n..(i + 1) * n];
            let g = d_tot[i];
            let c = &self.cache[i];
            // Q_tot = hᵀ|W2| + V2 relu(pre_v) + v2.
            gv2_bias[0] += g;
            for j in 0..e {
                self.relu[j] = c.pre_v[j].max(0.0);
                gv2[j] += g * self.relu[j];
                self.d_pre_v[j] = if c.pre_v[j] > 0.0 { g * v2[j] } else { 0.0 };
                self.d_raw_w2[j] = g * c.hidden[j] * c.raw_w2[j].signum();
                // elu'(z) = 1 for z > 0, else e^z = elu(z) + 1.
                let slope = if c.pre[j] > 0.0 {
                    1.0
                } else {
                    c.hidden[j] + 1.0
                };
                self.d_pre[j] = g * c.raw_w2[j].abs() * slope;
            }
            for (k, &qk) in qi.iter().enumerate() {
                let mut dqk = 0.0;
                for j in 0..e {
                    let w = c.raw_w1[k * e + j];
                    dqk += self.d_pre[j] * w.abs();
                    self.d_raw_w1[k * e + j] = self.d_pre[j] * qk * w.signum();
                }
                dq[i * n + k] = dqk;
            }
            affine_grad(&self.d_raw_w1, s, ga1, ga1_bias);
            affine_grad(&self.d_pre, s, gb1, gb1_bias);
            affine_grad(&self.d_raw_w2, s, ga2, ga2_bias);
            affine_grad(&self.d_pre_v, s, gv1, gv1_bias);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setup() -> (Mixer, Vec<f32>, Vec<f32>, usize) {
        let shape = MixerShape {
            agents: 3,
            state: 5,
            embed: 4,
        };
        let batch = 3;
        let mut rng = crate::test_stream(7);
        let mixer = Mixer::new(shape, batch, &mut rng);
        let q: Vec<f32> = (0..batch * 3)
            .map(|_| crate::uniform(&mut rng, -2.0, 2.0) as f32)
            .collect();
        let s: Vec<f32> = (0..batch * 5)
            .map(|_| crate::uniform(&mut rng, -1.0, 1.0) as f32)
            .collect();
        (mixer, q, s, batch)
    }

    /// `L = Σ_i c_i Q_tot_i` for fixed weights `c`, in f64 by the forward pass.
    fn loss(m: &mut Mixer, q: &[f32], s: &[f32], batch: usize) -> f64 {
        let mut out = vec![0.0; batch];
        m.forward(q, s, batch, &mut out);
        out.iter()
            .enumerate()
            .map(|(i, &v)| (i as f64 + 1.0) * v as f64)
            .sum()
    }

    #[test]
    fn the_hypernetworks_in_lanes_give_the_bits_of_one_row_at_a_time() {
        let mut rng = crate::test_stream(3);
        let mut draw = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| crate::uniform(&mut rng, -3.0, 3.0) as f32)
                .collect()
        };
        let (n, out) = (11, 37);
        let (w, b, states) = (draw(out * n), draw(out), draw(LANES * n));
        let mut st = vec![[0.0f32; LANES]; n];
        for (x, lanes) in st.iter_mut().enumerate() {
            for (r, v) in lanes.iter_mut().enumerate() {
                *v = states[r * n + x];
            }
        }
        let mut lanes = vec![[0.0f32; LANES]; out];
        affine_lanes(&w, &b, &st, |j, y| lanes[j] = *y);
        for r in 0..LANES {
            let mut y = vec![0.0f32; out];
            affine(&w, &b, &states[r * n..(r + 1) * n], &mut y);
            for j in 0..out {
                assert_eq!(lanes[j][r].to_bits(), y[j].to_bits(), "row {r}, output {j}");
            }
        }
    }

    #[test]
    fn a_rows_mix_does_not_depend_on_the_rows_beside_it() {
        // Eleven rows: a chunk of eight and one of three, whose unused lanes hold zeros.
        let shape = MixerShape {
            agents: 2,
            state: 6,
            embed: 5,
        };
        let batch = 11;
        let mut rng = crate::test_stream(9);
        let mut mixer = Mixer::new(shape, batch, &mut rng);
        let mut draw = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| crate::uniform(&mut rng, -2.0, 2.0) as f32)
                .collect()
        };
        let (q, s) = (draw(batch * 2), draw(batch * 6));
        let mut together = vec![0.0f32; batch];
        mixer.forward(&q, &s, batch, &mut together);
        for i in 0..batch {
            let mut alone = [0.0f32];
            mixer.forward(&q[i * 2..][..2], &s[i * 6..][..6], 1, &mut alone);
            assert_eq!(alone[0].to_bits(), together[i].to_bits(), "row {i}");
        }
    }

    #[test]
    fn the_gradient_matches_finite_differences() {
        let (mut m, q, s, batch) = setup();
        let d_tot: Vec<f32> = (0..batch).map(|i| i as f32 + 1.0).collect();
        let mut out = vec![0.0; batch];
        m.forward(&q, &s, batch, &mut out);
        let mut dq = vec![0.0; q.len()];
        let mut grads = vec![0.0; m.params().len()];
        m.backward(&q, &s, batch, &d_tot, &mut dq, &mut grads);
        // Small enough that no row crosses a kink of |.| or relu; f32 forward passes.
        let h = 2e-3f32;
        let close = |analytic: f32, numeric: f64, what: &str| {
            let err = (analytic as f64 - numeric).abs();
            assert!(
                err <= 2e-2 * (1.0 + numeric.abs()),
                "{what}: {analytic} vs {numeric}"
            );
        };
        for (k, &analytic) in grads.iter().enumerate() {
            let mut plus = m.clone();
            plus.params_mut()[k] += h;
            let mut minus = m.clone();
            minus.params_mut()[k] -= h;
            let numeric = (loss(&mut plus, &q, &s, batch) - loss(&mut minus, &q, &s, batch))
                / (2.0 * h as f64);
            close(analytic, numeric, &format!("parameter {k}"));
        }
        for (k, &analytic) in dq.iter().enumerate() {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            let numeric = (loss(&mut m.clone(), &qp, &s, batch)
                - loss(&mut m.clone(), &qm, &s, batch))
                / (2.0 * h as f64);
            close(analytic, numeric, &format!("Q {k}"));
        }
    }

    #[test]
    fn the_mix_is_monotonic_in_every_agents_value() {
        // QMIX's constraint (its eq. 5): ∂Q_tot/∂Q_k >= 0 for every agent and state.
        let (mut m, q, s, batch) = setup();
        let mut out = vec![0.0; batch];
        m.forward(&q, &s, batch, &mut out);
        let mut dq = vec![0.0; q.len()];
        let mut grads = vec![0.0; m.params().len()];
        m.backward(&q, &s, batch, &vec![1.0; batch], &mut dq, &mut grads);
        assert!(dq.iter().all(|&d| d >= 0.0), "{dq:?}");
    }

    #[test]
    fn a_value_by_hand() {
        // One agent, a state of one value 0, embedding 1: W1 = |a1|, b1 = c1, W2 = |a2|,
        // b2 = V2 relu(v1) + v2.
        let shape = MixerShape {
            agents: 1,
            state: 1,
            embed: 1,
        };
        // [A1, a1, B1, c1, A2, a2, V1, v1, V2, v2]
        let params = vec![9.0, -2.0, 9.0, 0.5, 9.0, -3.0, 9.0, 1.5, 2.0, 0.25];
        let mut m = Mixer::with_params(shape, 1, params);
        let mut out = [0.0];
        m.forward(&[1.0], &[0.0], 1, &mut out);
        // h = elu(1 * 2 + 0.5) = 2.5; Q_tot = 2.5 * 3 + 2 * 1.5 + 0.25 = 10.75.
        assert_eq!(out[0], 10.75);
        m.forward(&[-1.0], &[0.0], 1, &mut out);
        // h = elu(-2 + 0.5) = e^-1.5 - 1.
        let h = (-1.5f32).exp_m1();
        assert!((out[0] - (3.0 * h + 3.25)).abs() < 1e-6, "{}", out[0]);
    }
}
