//! One agent's deep Q-network as the learners use it: online network, optional target
//! network, optional policy average, Adam, and preallocated buffers for acting,
//! bootstrapping and fitting.

use super::bootstrap_cache::BootstrapCache;
use super::config::{LearnConfig, Optimizer};
use super::learner::LearnError;
use super::replay::Batch;
use crate::checkpoint::{StateError, StateReader, StateWriter};
use crate::game::argmax;
use crate::nn::buffer::{self, AlignedVec};
use crate::nn::{Adam, GradRows, LossKind, Mlp, MlpShape, clip_grad_norm, loss_and_grad};
use crate::rng::Rng64;

/// A minibatch activation buffer that a learner's networks share: they run one after another
/// in a step, so one buffer stays in cache instead of one per network taking turns. A network
/// holds it for the whole of a pass (a bootstrap evaluation, a fit and its backward pass), so
/// sharing never changes a value. A clone gets a buffer of its own.
#[derive(Debug)]
struct SharedScratch(std::sync::Arc<std::sync::Mutex<AlignedVec>>);

impl SharedScratch {
    fn new(len: usize) -> Self {
        Self(std::sync::Arc::new(std::sync::Mutex::new(buffer::zeros(
            len,
        ))))
    }

    /// The buffer, for one pass. (A panic elsewhere cannot leave it inconsistent: it is
    /// scratch, written before it is read.)
    fn lock(&self) -> std::sync::MutexGuard<'_, AlignedVec> {
        self.0
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

impl Clone for SharedScratch {
    fn clone(&self) -> Self {
        Self(std::sync::Arc::new(std::sync::Mutex::new(
            self.lock().clone(),
        )))
    }
}

/// Online, target and policy networks of one agent with their optimiser and scratch space.
#[derive(Debug, Clone)]
pub struct QNetwork {
    name: &'static str,
    online: Mlp,
    target: Option<Mlp>,
    /// The running average of the online weights that greedy evaluation and the saved
    /// weights use (`learn.policy_average`); `None` without averaging.
    policy: Option<Mlp>,
    policy_rate: f32,
    /// Acting (`q_values`) uses `policy` rather than `online` (greedy evaluation).
    act_with_policy: bool,
    adam: Adam,
    /// Dense Adam or the lazy one (`learn.optimizer`).
    optimizer: Optimizer,
    loss: LossKind,
    huber_delta: f32,
    grad_clip: f64,
    sync_every: u64,
    updates: u64,
    /// Counts the target network's changes (syncs and loads), for [`QNetwork::bootstrap_version`].
    target_version: u64,
    /// Bootstrap values remembered per replay transition until the target changes.
    cache: BootstrapCache,
    // Scratch, sized once for the minibatch.
    act_hidden: AlignedVec,
    act_out: Vec<f32>,
    /// The minibatch's hidden activations: of the bootstrap passes, then of the fit (whose
    /// backward pass reads them). One buffer for all, shared with the learner's other
    /// networks ([`QNetwork::share_scratch_with`]), so it stays in cache between them.
    hidden: SharedScratch,
    grads: AlignedVec,
    q: Vec<f32>,
    grad_out: Vec<f32>,
    next_out: Vec<f32>,
    cols: Vec<usize>,
    /// Observations times the networks' input scale (unused without one).
    scaled: Vec<f32>,
    /// Per output, a minibatch row of `bootstrap_max_over` waiting for a partner.
    waiting: Vec<Option<usize>>,
    grad_rows: GradRows,
}

impl QNetwork {
    /// A new agent network `input -> hidden tanh -> output`.
    pub fn new(
        name: &'static str,
        input: usize,
        output: usize,
        config: &LearnConfig,
        init_rng: &mut Rng64,
    ) -> Self {
        let shape = MlpShape {
            input,
            hidden: config.hidden,
            output,
        };
        let online = Mlp::new(shape, config.init, init_rng);
        let target = (config.target_sync > 0).then(|| online.clone());
        let policy = (config.policy_average > 0.0).then(|| online.clone());
        let b = config.batch_size;
        Self {
            name,
            // Adam, the gradient and target copies run over the stored parameters, pads
            // included (they stay zero).
            adam: Adam::new(config.adam(), shape.storage_len()),
            optimizer: config.optimizer,
            online,
            target,
            policy,
            policy_rate: config.policy_average as f32,
            act_with_policy: false,
            loss: config.loss,
            huber_delta: config.huber_delta as f32,
            grad_clip: config.grad_clip,
            sync_every: config.target_sync as u64,
            updates: 0,
            target_version: 0,
            cache: config.bootstrap_cache_for(input),
            act_hidden: buffer::zeros(shape.hidden_len(1)),
            act_out: vec![0.0; output],
            hidden: SharedScratch::new(shape.hidden_len(b)),
            grads: buffer::zeros(shape.storage_len()),
            q: vec![0.0; b],
            grad_out: vec![0.0; b],
            // A minibatch's outputs, or two rows' chosen ones (`bootstrap_max_over`).
            next_out: vec![0.0; b.max(2) * output],
            cols: vec![0; output],
            scaled: Vec::new(),
            waiting: vec![None; output],
            // Clipping needs the whole gradient's norm, so it keeps the gradient dense.
            grad_rows: if config.grad_clip > 0.0 {
                GradRows::new(output)
            } else {
                GradRows::sparse(output)
            },
        }
    }

    /// Gives the online, target and policy networks a fixed factor per input (`learn.scale_inputs`);
    /// see [`Mlp::set_input_scale`].
    pub fn with_input_scale(mut self, scale: Option<&[f32]>) -> Self {
        self.online.set_input_scale(scale);
        for net in self.target.iter_mut().chain(self.policy.iter_mut()) {
            net.set_input_scale(scale);
        }
        let rows = self.q.len().max(1);
        self.scaled = vec![
            0.0;
            if scale.is_some() {
                rows * self.online.shape().input
            } else {
                0
            }
        ];
        self
    }

    /// Uses `other`'s minibatch activation buffer instead of its own (a learner's networks run
    /// one after another, so one buffer serves them all and stays in cache). The values are
    /// the same either way. Panics if the buffers' sizes differ.
    pub fn share_scratch_with(&mut self, other: &QNetwork) {
        if std::sync::Arc::ptr_eq(&self.hidden.0, &other.hidden.0) {
            return;
        }
        // One lock at a time: the two may be one buffer shared through a third network.
        let mine = self.hidden.lock().len();
        let theirs = other.hidden.lock().len();
        assert_eq!(
            mine, theirs,
            "share_scratch_with: networks of different hidden widths or minibatches"
        );
        self.hidden = SharedScratch(std::sync::Arc::clone(&other.hidden.0));
    }

    /// The network's name in logs and files.
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// The online network.
    pub fn online(&self) -> &Mlp {
        &self.online
    }

    /// The online network, mutable (for loading weights).
    pub fn online_mut(&mut self) -> &mut Mlp {
        &mut self.online
    }

    /// The target network, if there is one.
    pub fn target(&self) -> Option<&Mlp> {
        self.target.as_ref()
    }

    /// The policy weights: the running average of the online weights with
    /// `learn.policy_average > 0`, else the online network itself. What is saved to
    /// `weights.safetensors` and evaluated greedily.
    pub fn policy(&self) -> &Mlp {
        self.policy.as_ref().unwrap_or(&self.online)
    }

    /// Whether [`QNetwork::q_values`] uses the policy weights (greedy evaluation) or the online
    /// network (acting during training, the default).
    pub fn act_with_policy(&mut self, on: bool) {
        self.act_with_policy = on;
    }

    /// Adam's state.
    pub fn optimizer(&self) -> &Adam {
        &self.adam
    }

    /// Updates applied so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Adam's step size from the next update on (`LearnConfig::learning_rate_at`).
    pub fn set_learning_rate(&mut self, learning_rate: f64) {
        self.adam.set_learning_rate(learning_rate);
    }

    /// Copies the online weights into the target network.
    pub fn sync_target(&mut self) {
        if let Some(t) = &mut self.target {
            t.copy_from(&self.online);
            self.target_version += 1;
        }
    }

    /// Makes the target network and the policy average equal to the online network (after
    /// loading weights into it).
    pub fn sync_to_online(&mut self) {
        self.sync_target();
        if let Some(p) = &mut self.policy {
            p.copy_from(&self.online);
        }
    }

    /// Which weights the bootstrap values come from: the same number means the same target
    /// network, so a bootstrap value computed under it still holds. `None` without a target
    /// network: bootstrap values then come from the online network, which every update
    /// changes.
    fn bootstrap_version(&self) -> Option<u64> {
        self.target.as_ref().map(|_| self.target_version)
    }

    /// The outputs `cols` only for one observation, into `out` (the same values as those
    /// entries of [`QNetwork::q_values`]): of the online network, or of the policy weights
    /// after `act_with_policy(true)`.
    pub fn q_values_at(&mut self, obs: &[f32], cols: &[usize], out: &mut [f32]) {
        let net = match &self.policy {
            Some(p) if self.act_with_policy => p,
            _ => &self.online,
        };
        let x = net.scaled_inputs(obs, &mut self.scaled);
        net.forward_hidden(x, 1, &mut self.act_hidden);
        let row = net.hidden_row(&self.act_hidden, 0);
        net.outputs_at(row, cols, out);
    }

    /// All outputs for one observation: of the online network, or of the policy weights
    /// after `act_with_policy(true)`.
    pub fn q_values(&mut self, obs: &[f32]) -> &[f32] {
        let net = match &self.policy {
            Some(p) if self.act_with_policy => p,
            _ => &self.online,
        };
        let x = net.scaled_inputs(obs, &mut self.scaled);
        net.forward(x, 1, &mut self.act_hidden, &mut self.act_out);
        &self.act_out
    }

    /// `max_u Q_boot(o'_i, u)` for every row `i` of `batch` (agent `agent`'s next observations)
    /// into `max`, and the argmax into `arg` when given: the bootstrap value of Algorithm 1,
    /// line 10, from the target network (the online one without). Rows whose transition was
    /// evaluated before under the same target network take the value remembered then
    /// (`BootstrapCache`); the others are evaluated together.
    pub fn next_max(
        &mut self,
        batch: &Batch,
        agent: usize,
        max: &mut [f32],
        arg: Option<&mut [usize]>,
    ) -> Result<(), LearnError> {
        let version = self.bootstrap_version();
        let mut cache = std::mem::take(&mut self.cache);
        let result = cache.fill(
            batch,
            agent,
            version,
            |_| 0,
            max,
            arg,
            |obs, n, _, m, a| self.bootstrap_max(obs, n, m, a),
        );
        self.cache = cache;
        result
    }

    /// `max_u Q_boot(o'_i, column(key[i], u))` over `u in 0..count` for every row `i` of
    /// `batch`: the maximum over the outputs a key names (P's target: the column of
    /// `F^I(o^I')`, eq. 10). Only those outputs are evaluated, and a remembered value holds
    /// only for the same key.
    pub fn next_max_over(
        &mut self,
        batch: &Batch,
        agent: usize,
        keys: &[usize],
        count: usize,
        column: impl Fn(usize, usize) -> usize,
        max: &mut [f32],
    ) -> Result<(), LearnError> {
        let version = self.bootstrap_version();
        let mut cache = std::mem::take(&mut self.cache);
        let key = |row: usize| keys[row] as u32;
        let result = cache.fill(
            batch,
            agent,
            version,
            key,
            max,
            None,
            |obs, n, rows, m, _| {
                self.bootstrap_max_over(obs, n, count, |r, u| column(keys[rows[r]], u), m)
            },
        );
        self.cache = cache;
        result
    }

    /// Every output of the bootstrap network (the target network; the online one without)
    /// for each row of `next_obs`: `batch x outputs`, row-major. Not cached: for learners whose
    /// bootstrap value needs a row's whole table (a Nash or a leader-follower solve over two
    /// networks' outputs).
    pub fn next_values(&mut self, next_obs: &[f32], batch: usize) -> &[f32] {
        self.batch_outputs(true, next_obs, batch)
    }

    /// Every output for each row of `obs`, `batch x outputs` into `next_out`: of the bootstrap
    /// network with `bootstrap` (the target network, or the online one when there is none:
    /// `target_sync = 0`, the paper's literal algorithm), else of the online network.
    fn batch_outputs(&mut self, bootstrap: bool, obs: &[f32], batch: usize) -> &[f32] {
        let o = self.online.shape().output;
        let net = match &self.target {
            Some(target) if bootstrap => target,
            _ => &self.online,
        };
        let x = net.scaled_inputs(obs, &mut self.scaled);
        net.forward(x, batch, &mut self.hidden.lock(), &mut self.next_out);
        &self.next_out[..batch * o]
    }

    /// The online network's `Q(o_i, cols[i])` for each row `i` of `obs`, into `out` (VDN's
    /// other term of the team value).
    pub fn online_values_at(&mut self, obs: &[f32], batch: usize, cols: &[usize], out: &mut [f32]) {
        let o = self.online.shape().output;
        let q = self.batch_outputs(false, obs, batch);
        for (i, (v, &c)) in out.iter_mut().zip(cols).enumerate().take(batch) {
            *v = q[i * o + c];
        }
    }

    /// `(hits, lookups)` of this network's bootstrap cache: how many minibatch rows took a
    /// remembered value, of how many.
    pub fn cache_hits(&self) -> (u64, u64) {
        self.cache.hits()
    }

    /// [`QNetwork::cache_hits`] summed over a learner's networks.
    pub fn cache_hits_of(nets: &[QNetwork]) -> (u64, u64) {
        nets.iter()
            .map(|n| n.cache_hits())
            .fold((0, 0), |(h, n), (dh, dn)| (h + dh, n + dn))
    }

    /// For each row of `next_obs`, `max_j Q_boot(o', j)` into `max` and, when given, the
    /// argmax into `arg`. Every output is evaluated.
    fn bootstrap_max(
        &mut self,
        next_obs: &[f32],
        batch: usize,
        max: &mut [f32],
        mut arg: Option<&mut [usize]>,
    ) -> Result<(), LearnError> {
        let (o, name) = (self.online.shape().output, self.name);
        let q = self.batch_outputs(true, next_obs, batch);
        for i in 0..batch {
            let row = &q[i * o..(i + 1) * o];
            let j = argmax(row, name).map_err(|e| LearnError::from_game(name, e))?;
            max[i] = row[j];
            if let Some(arg) = arg.as_deref_mut() {
                arg[i] = j;
            }
        }
        Ok(())
    }

    /// For each row, the online network's greedy action at `next_obs` (`F^I` of eq. 12).
    pub fn online_argmax(
        &mut self,
        next_obs: &[f32],
        batch: usize,
        arg: &mut [usize],
    ) -> Result<(), LearnError> {
        let (o, name) = (self.online.shape().output, self.name);
        let q = self.batch_outputs(false, next_obs, batch);
        for (i, a) in arg.iter_mut().enumerate().take(batch) {
            let row = &q[i * o..(i + 1) * o];
            *a = argmax(row, name).map_err(|e| LearnError::from_game(name, e))?;
        }
        Ok(())
    }

    /// For each row `i`, `max_u Q_boot(o'_i, column(i, u))` over `u in 0..count`: only the
    /// `count` outputs named are computed (P's target needs 9 of its 81). Rows that name the
    /// same outputs (P's rows with the same `F^I`) are evaluated two at a time, sharing each
    /// load of the weights; the values do not depend on the pairing.
    fn bootstrap_max_over(
        &mut self,
        next_obs: &[f32],
        batch: usize,
        count: usize,
        column: impl Fn(usize, usize) -> usize,
        max: &mut [f32],
    ) -> Result<(), LearnError> {
        // Bootstrap values come from the target network, or from the online one when there is
        // none (`target_sync = 0`, the paper's literal algorithm).
        let net = self.target.as_ref().unwrap_or(&self.online);
        let x = net.scaled_inputs(next_obs, &mut self.scaled);
        let mut hidden = self.hidden.lock();
        net.forward_hidden(x, batch, &mut hidden);
        let (cols, values) = (&mut self.cols[..count], &mut self.next_out[..2 * count]);
        let (v0, v1) = values.split_at_mut(count);
        // A NaN output makes its row's maximum NaN; the first such row in order is reported
        // once all are done, so the error does not depend on how rows were paired (nor on
        // which rows a `BootstrapCache` left to evaluate).
        let best = |values: &[f32]| {
            let mut best = f32::NEG_INFINITY;
            for &v in values {
                if v.is_nan() {
                    return f32::NAN;
                }
                best = best.max(v);
            }
            best
        };
        let same_columns = |i: usize, j: usize| (0..count).all(|u| column(i, u) == column(j, u));
        // A row waits, under its first output, for a later row with the same outputs.
        let waiting = &mut self.waiting;
        waiting.fill(None);
        let columns_of = |i: usize, cols: &mut [usize]| {
            for (u, c) in cols.iter_mut().enumerate() {
                *c = column(i, u);
            }
        };
        // Row `i` alone: its outputs into `out`, and their maximum.
        let single = |i: usize, cols: &mut [usize], out: &mut [f32]| {
            columns_of(i, cols);
            net.outputs_at(net.hidden_row(&hidden, i), cols, out);
            best(out)
        };
        for i in 0..batch {
            let key = column(i, 0);
            match waiting[key] {
                Some(j) if same_columns(i, j) => {
                    waiting[key] = None;
                    columns_of(i, cols);
                    let rows = [j, i].map(|r| net.hidden_row(&hidden, r));
                    net.outputs_at_pair(rows, cols, v0, v1);
                    max[j] = best(v0);
                    max[i] = best(v1);
                }
                Some(j) => {
                    max[j] = single(j, cols, v0);
                    waiting[key] = Some(i);
                }
                None => waiting[key] = Some(i),
            }
        }
        for &j in waiting.iter().flatten() {
            max[j] = single(j, cols, v0);
        }
        if let Some(i) = (0..batch).find(|&i| max[i].is_nan()) {
            single(i, cols, v0);
            let u = v0.iter().position(|v| v.is_nan()).unwrap_or(0);
            return Err(LearnError::Diverged {
                network: self.name,
                what: format!("Q(o', {}) in a target", column(i, u)),
            });
        }
        Ok(())
    }

    /// One gradient step on `mean loss(ℓ_i - Q(o_i, a_i))` (Algorithm 1, line 12), where
    /// `cols[i]` is the output index of the action taken in row `i`. Returns the loss.
    pub fn fit(
        &mut self,
        obs: &[f32],
        batch: usize,
        cols: &[usize],
        targets: &[f32],
    ) -> Result<f32, LearnError> {
        // The scratch buffers are taken out of `self` (no allocation) while `descend` steps.
        let mut scaled = std::mem::take(&mut self.scaled);
        let obs = self.online.scaled_inputs(obs, &mut scaled);
        let shared = std::sync::Arc::clone(&self.hidden.0);
        let mut hidden = shared.lock().unwrap_or_else(|p| p.into_inner());
        self.online.forward_hidden(obs, batch, &mut hidden);
        for (i, (q, &col)) in self.q.iter_mut().zip(cols).enumerate().take(batch) {
            // The one output per row the loss needs.
            *q = self
                .online
                .output_at(self.online.hidden_row(&hidden, i), col);
        }
        let loss = loss_and_grad(
            self.loss,
            self.huber_delta,
            &self.q[..batch],
            &targets[..batch],
            &mut self.grad_out[..batch],
        );
        if !loss.is_finite() {
            drop(hidden);
            self.scaled = scaled;
            return Err(LearnError::Diverged {
                network: self.name,
                what: format!("the TD loss ({loss})"),
            });
        }
        self.descend(obs, &hidden, batch, cols);
        drop(hidden);
        self.scaled = scaled;
        Ok(loss)
    }

    /// One gradient step for a loss whose gradient at `Q(o_i, a_i)` the caller computed
    /// (`grad[i]`, `a_i` = `cols[i]`): QMIX's mixer hands each agent network its share of
    /// the team loss this way. The same step as [`QNetwork::fit`] otherwise.
    pub fn fit_gradient(
        &mut self,
        obs: &[f32],
        batch: usize,
        cols: &[usize],
        grad: &[f32],
    ) -> Result<(), LearnError> {
        if let Some(g) = grad[..batch].iter().find(|g| !g.is_finite()) {
            return Err(LearnError::Diverged {
                network: self.name,
                what: format!("the gradient of the loss ({g})"),
            });
        }
        self.grad_out[..batch].copy_from_slice(&grad[..batch]);
        let mut scaled = std::mem::take(&mut self.scaled);
        let x = self.online.scaled_inputs(obs, &mut scaled);
        let shared = std::sync::Arc::clone(&self.hidden.0);
        let mut hidden = shared.lock().unwrap_or_else(|p| p.into_inner());
        self.online.forward_hidden(x, batch, &mut hidden);
        self.descend(x, &hidden, batch, cols);
        drop(hidden);
        self.scaled = scaled;
        Ok(())
    }

    /// The backward pass of `grad_out` at `cols`, Adam's step, the policy average and the
    /// target's sync: what [`QNetwork::fit`] and [`QNetwork::fit_gradient`] share.
    fn descend(&mut self, obs: &[f32], hidden: &[f32], batch: usize, cols: &[usize]) {
        self.online.backward_one_hot_reusing(
            obs,
            hidden,
            batch,
            cols,
            &self.grad_out,
            &mut self.grads,
            &mut self.grad_rows,
        );
        if self.optimizer == Optimizer::SparseAdam {
            // Only the rows of `W2` the minibatch took (and the hidden layer) move.
            let ranges = self
                .online
                .shape()
                .ranges_with_gradient(self.grad_rows.written());
            if self.grad_clip > 0.0 {
                clip_grad_norm(&mut self.grads, self.grad_clip);
            }
            self.adam
                .step_lazy(self.online.params_mut(), &self.grads, ranges);
        } else if self.grad_clip > 0.0 {
            clip_grad_norm(&mut self.grads, self.grad_clip);
            self.adam.step(self.online.params_mut(), &self.grads);
        } else {
            // Only the rows of `W2` the minibatch took have a gradient (the others' stale
            // values are not read): the same bits as a step over the zeroed gradient.
            let ranges = self
                .online
                .shape()
                .ranges_with_gradient(self.grad_rows.written());
            self.adam
                .step_sparse(self.online.params_mut(), &self.grads, ranges);
        }
        if let Some(p) = &mut self.policy {
            // Polyak averaging of the iterates: θ_policy ← θ_policy + τ (θ − θ_policy).
            p.average_towards(&self.online, self.policy_rate);
        }
        self.updates += 1;
        if self.sync_every > 0 && self.updates.is_multiple_of(self.sync_every) {
            self.sync_target();
        }
    }

    /// `Q(o_i, a_i)` of the last [`QNetwork::fit`]'s rows, as the online network gave them
    /// before that step.
    pub fn fitted_values(&self) -> &[f32] {
        &self.q
    }

    /// Saves online, target and policy weights, Adam's moments and step count, and the update count.
    /// Vectors are saved in the logical layout (without the storage pads), so a checkpoint
    /// does not depend on how memory is laid out.
    pub fn save_state(&self, w: &mut StateWriter) {
        let n = self.name;
        let s = self.online.shape();
        w.f32s(&format!("{n}.online"), &self.online.logical_params());
        if let Some(t) = &self.target {
            w.f32s(&format!("{n}.target"), &t.logical_params());
        }
        if let Some(p) = &self.policy {
            w.f32s(&format!("{n}.policy"), &p.logical_params());
        }
        let (m, v) = self.adam.moments();
        w.f32s(&format!("{n}.adam.m"), &s.gather(m));
        w.f32s(&format!("{n}.adam.v"), &s.gather(v));
        w.value(&format!("{n}.adam.t"), &self.adam.steps());
        w.value(&format!("{n}.updates"), &self.updates);
    }

    /// Restores what [`QNetwork::save_state`] saved; sizes must match this network's.
    pub fn load_state(&mut self, r: &StateReader) -> Result<(), StateError> {
        // Whatever is loaded (or half-loaded, on an error) is a new target network.
        self.target_version += 1;
        let n = self.name;
        let s = self.online.shape();
        // Read into the logical layout, then scatter into storage (whose pads stay zero).
        let mut logical = vec![0.0; s.parameter_count()];
        let mut read = |key: &str, into: &mut [f32]| -> Result<(), StateError> {
            r.f32s_into(&format!("{n}.{key}"), &mut logical)?;
            into.fill(0.0);
            s.scatter(&logical, into);
            Ok(())
        };
        read("online", self.online.params_mut())?;
        if let Some(t) = &mut self.target {
            read("target", t.params_mut())?;
        }
        let mut m = vec![0.0; s.storage_len()];
        let mut v = vec![0.0; s.storage_len()];
        read("adam.m", &mut m)?;
        read("adam.v", &mut v)?;
        let t: u64 = r.value(&format!("{n}.adam.t"))?;
        self.adam.restore(&m, &v, t);
        self.updates = r.value(&format!("{n}.updates"))?;
        if let Some(p) = &mut self.policy {
            if r.has(&format!("{n}.policy")) {
                read("policy", p.params_mut())?;
            } else {
                // A checkpoint from before `learn.policy_average`: the average starts here.
                p.copy_from(&self.online);
            }
        }
        Ok(())
    }
}

/// `ℓ_i = r_i` on a terminal transition, else `r_i + γ · next_i` (Algorithm 1, lines 9-10).
pub fn td_targets(rewards: &[f32], terminated: &[bool], next: &[f32], gamma: f32, out: &mut [f32]) {
    for (((o, &r), &t), &n) in out.iter_mut().zip(rewards).zip(terminated).zip(next) {
        *o = if t { r } else { r + gamma * n };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand_xoshiro::rand_core::SeedableRng;

    #[test]
    fn the_policy_weights_are_a_running_average_that_acts_only_when_asked() {
        let config = LearnConfig {
            hidden: 16,
            batch_size: 3,
            policy_average: 0.25,
            ..LearnConfig::default()
        };
        let mut net = QNetwork::new("I", 4, 9, &config, &mut Rng64::seed_from_u64(5));
        let obs: Vec<f32> = (0..12).map(|i| (i as f32 * 0.3).sin()).collect();
        // By hand: θ̄ ← θ̄ + 0.25 (θ − θ̄) after each update, from θ̄ = θ_0.
        let mut average = net.online().params().to_vec();
        for _ in 0..4 {
            net.fit(&obs, 3, &[0, 4, 8], &[1.0, -1.0, 0.5]).unwrap();
            for (a, &w) in average.iter_mut().zip(net.online().params().iter()) {
                *a += 0.25 * (w - *a);
            }
        }
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(net.policy().params()), bits(&average));
        assert_ne!(bits(net.policy().params()), bits(net.online().params()));
        // Acting uses the online network unless told to use the policy weights.
        let q = |m: &Mlp| {
            let (mut h, mut out) = (vec![0.0; m.shape().hidden_len(1)], vec![0.0; 9]);
            m.forward(&obs[..4], 1, &mut h, &mut out);
            out
        };
        let (online, policy) = (q(net.online()), q(net.policy()));
        assert_eq!(bits(net.q_values(&obs[..4])), bits(&online));
        net.act_with_policy(true);
        assert_eq!(bits(net.q_values(&obs[..4])), bits(&policy));
        // A checkpoint carries the average; loading weights resets it to them.
        let mut w = StateWriter::new();
        net.save_state(&mut w);
        let mut other = QNetwork::new("I", 4, 9, &config, &mut Rng64::seed_from_u64(6));
        let r = StateReader::from_bytes(&w.to_bytes(), "test").unwrap();
        other.load_state(&r).unwrap();
        assert_eq!(bits(other.policy().params()), bits(&average));
        other.sync_to_online();
        assert_eq!(bits(other.policy().params()), bits(net.online().params()));
        // A checkpoint without an average (an earlier version's) starts it at its weights.
        let plain = LearnConfig {
            policy_average: 0.0,
            ..config.clone()
        };
        let mut w = StateWriter::new();
        QNetwork::new("I", 4, 9, &plain, &mut Rng64::seed_from_u64(8)).save_state(&mut w);
        let r = StateReader::from_bytes(&w.to_bytes(), "old").unwrap();
        other.load_state(&r).unwrap();
        assert_eq!(bits(other.policy().params()), bits(other.online().params()));
    }

    #[test]
    fn a_nan_target_names_the_first_row_in_order_whatever_the_pairing() {
        // Rows 0 and 2 share F^I = 2 and are paired when row 2 comes; rows 1 and 3 (F^I = 5)
        // when row 3 does. Rows 1 and 2 diverge: row 1 is reported, though row 2's pair was
        // evaluated first, so dropping row 0 (as a bootstrap cache hit would) changes nothing.
        let config = LearnConfig {
            hidden: 16,
            batch_size: 4,
            ..LearnConfig::default()
        };
        let mut net = QNetwork::new("P", 8, 81, &config, &mut Rng64::seed_from_u64(3));
        let follower = [2usize, 5, 2, 5];
        let mut obs = vec![0.1f32; 4 * 8];
        obs[8] = f32::NAN;
        obs[16] = f32::NAN;
        let mut max = vec![0.0; 4];
        let e = net
            .bootstrap_max_over(&obs, 4, 9, |i, u| 9 * u + follower[i], &mut max)
            .unwrap_err()
            .to_string();
        assert!(e.contains("Q(o', 5) in a target"), "{e}");
        let e = net
            .bootstrap_max_over(&obs[8..], 3, 9, |i, u| 9 * u + follower[i + 1], &mut max)
            .unwrap_err()
            .to_string();
        assert!(e.contains("Q(o', 5) in a target"), "{e}");
    }

    #[test]
    fn paired_rows_get_the_same_target_values_as_single_rows() {
        // P's shape at a small width (100 units: a whole block and a tail in the kernels), 9
        // rows of which rows 0, 3, 4 and 8 share their outputs (two pairs), as do 1 and 6.
        let config = LearnConfig {
            hidden: 100,
            batch_size: 9,
            ..LearnConfig::default()
        };
        let mut net = QNetwork::new("P", 8, 81, &config, &mut Rng64::seed_from_u64(7));
        let (batch, count) = (9, 9);
        let follower = [2usize, 5, 0, 2, 2, 7, 5, 1, 2];
        let obs: Vec<f32> = (0..batch * 8).map(|i| (i as f32 * 0.77).sin()).collect();
        let mut max = vec![f32::NAN; batch];
        net.bootstrap_max_over(&obs, batch, count, |i, u| 9 * u + follower[i], &mut max)
            .unwrap();
        // The same maxima from every output of each row alone.
        let target = net.target().unwrap().clone();
        let mut hidden = vec![0.0; target.shape().hidden_len(1)];
        let mut out = vec![0.0; 81];
        for i in 0..batch {
            target.forward(&obs[i * 8..(i + 1) * 8], 1, &mut hidden, &mut out);
            let want = (0..count)
                .map(|u| out[9 * u + follower[i]])
                .fold(f32::NEG_INFINITY, f32::max);
            assert_eq!(max[i].to_bits(), want.to_bits(), "row {i}");
        }
    }

    #[test]
    fn an_input_scale_is_the_unscaled_network_on_scaled_observations() {
        // Acting, every bootstrap path and a fit of a network with a scale give the bits of
        // the same network without one fed `s ⊙ x`; and they differ from it fed `x`.
        let config = LearnConfig {
            hidden: 40,
            batch_size: 5,
            target_sync: 1,
            ..LearnConfig::default()
        };
        let scale = [1.0f32, 1.0, 0.3, 4.5, 1.0, 1.0, 0.3, 4.5];
        let build = || QNetwork::new("P", 8, 81, &config, &mut Rng64::seed_from_u64(11));
        let mut scaled = build().with_input_scale(Some(&scale));
        let mut plain = build();
        let obs: Vec<f32> = (0..5 * 8).map(|i| (i as f32 * 0.41).cos()).collect();
        let pre: Vec<f32> = obs
            .iter()
            .enumerate()
            .map(|(i, v)| v * scale[i % 8])
            .collect();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            bits(scaled.q_values(&obs[..8])),
            bits(plain.q_values(&pre[..8]))
        );
        assert_ne!(
            bits(scaled.q_values(&obs[..8])),
            bits(plain.q_values(&obs[..8]))
        );
        let cols = [3usize, 80, 0, 41, 9];
        let targets = [0.5f32, -1.0, 0.25, 0.0, 2.0];
        for _ in 0..3 {
            let a = scaled.fit(&obs, 5, &cols, &targets).unwrap();
            let b = plain.fit(&pre, 5, &cols, &targets).unwrap();
            assert_eq!(a.to_bits(), b.to_bits());
        }
        let (mut m1, mut m2) = (vec![0.0; 5], vec![0.0; 5]);
        let (mut a1, mut a2) = (vec![0; 5], vec![0; 5]);
        scaled
            .bootstrap_max(&obs, 5, &mut m1, Some(&mut a1))
            .unwrap();
        plain
            .bootstrap_max(&pre, 5, &mut m2, Some(&mut a2))
            .unwrap();
        assert_eq!((bits(&m1), &a1), (bits(&m2), &a2));
        scaled.online_argmax(&obs, 5, &mut a1).unwrap();
        plain.online_argmax(&pre, 5, &mut a2).unwrap();
        assert_eq!(a1, a2);
        let column = |i: usize, u: usize| 9 * u + cols[i] % 9;
        scaled
            .bootstrap_max_over(&obs, 5, 9, column, &mut m1)
            .unwrap();
        plain
            .bootstrap_max_over(&pre, 5, 9, column, &mut m2)
            .unwrap();
        assert_eq!(bits(&m1), bits(&m2));
        assert_eq!(scaled.target().unwrap().input_scale(), Some(&scale[..]));
    }
}
