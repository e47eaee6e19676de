//! Nash equilibria of a bimatrix game `(A, B)` (row player P with payoffs `A`, column player I
//! with `B`, both `m x n`), for the game-theoretic baseline (GT-RL / Nash-DQN) and for the
//! matrix-game suite's known answers.
//!
//! Selection rule, one equilibrium per game (a learner needs one to act on and bootstrap from):
//! 1. If pure equilibria exist, the one with the largest total payoff `A + B`; ties go to the
//!    lowest joint index `n a^P + a^I` (as everywhere in [`crate::game`]).
//! 2. Otherwise the equilibrium the Lemke-Howson algorithm reaches from dropping label 0 (P's
//!    first action), with the lexicographic ratio test, so degenerate games do not cycle.
//!
//! Arithmetic is `f64` on payoffs shifted to be at least 1 (an equilibrium does not change
//! when a player's payoffs are shifted); each player's values are reported on the payoffs
//! given. The solver keeps its tableaux between calls, so a learner's step allocates nothing.

use super::payoff::GameError;

/// One equilibrium: each player's mixed strategy and expected payoff.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// P's probabilities over its `m` actions.
    pub row: Vec<f64>,
    /// I's probabilities over its `n` actions.
    pub col: Vec<f64>,
    /// `x^T A y`, P's expected payoff.
    pub value_p: f64,
    /// `x^T B y`, I's expected payoff.
    pub value_i: f64,
    /// `(a^P, a^I)` when the equilibrium is pure.
    pub pure: Option<(usize, usize)>,
}

impl Equilibrium {
    /// The joint action played: each player's most probable action (lowest index on ties);
    /// the equilibrium itself when it is pure.
    pub fn joint(&self) -> (usize, usize) {
        self.pure
            .unwrap_or_else(|| (most_probable(&self.row), most_probable(&self.col)))
    }
}

fn most_probable(p: &[f64]) -> usize {
    let mut best = 0;
    for (k, &v) in p.iter().enumerate() {
        if v > p[best] {
            best = k;
        }
    }
    best
}

/// Every pure equilibrium `(a^P, a^I)`, in row-major order: `A[a^P][a^I]` is a best row
/// against column `a^I` and `B[a^P][a^I]` a best column against row `a^P`.
pub fn pure_equilibria(a: &[f64], b: &[f64], m: usize, n: usize) -> Vec<(usize, usize)> {
    (0..m * n)
        .filter(|&k| is_pure_equilibrium(a, b, m, n, k / n, k % n))
        .map(|k| (k / n, k % n))
        .collect()
}

fn is_pure_equilibrium(a: &[f64], b: &[f64], m: usize, n: usize, i: usize, j: usize) -> bool {
    let best_row = (0..m).all(|r| a[r * n + j] <= a[i * n + j]);
    let best_col = (0..n).all(|c| b[i * n + c] <= b[i * n + j]);
    best_row && best_col
}

/// Most Lemke-Howson pivots tried before giving up (a 9x9 game takes a handful).
const MAX_PIVOTS: usize = 10_000;

/// A reusable solver for `m x n` games.
#[derive(Debug, Clone)]
pub struct NashSolver {
    m: usize,
    n: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    /// P's polytope `{x >= 0, Bᵀx <= 1}`: `n` rows over labels `0..m+n` and the right-hand side.
    row_tableau: Tableau,
    /// I's polytope `{y >= 0, Ay <= 1}`: `m` rows.
    col_tableau: Tableau,
    equilibrium: Equilibrium,
}

/// A simplex tableau over the `m + n` labels: label `i < m` is P's action `i` (its variable
/// `x_i`, or the slack of row `i` of `Ay <= 1`), label `m + j` is I's action `j`.
#[derive(Debug, Clone)]
struct Tableau {
    rows: usize,
    /// `rows x (labels + 1)`, the last column the right-hand side.
    t: Vec<f64>,
    /// The basic label of each row.
    basis: Vec<usize>,
    /// The labels of the initial basis (the slacks), in order: the lexicographic tie-break.
    initial: Vec<usize>,
}

impl Tableau {
    fn width(&self) -> usize {
        self.t.len() / self.rows.max(1)
    }

    /// Pivots `entering` into the basis; returns the label that leaves, or `None` when the
    /// column has no positive entry (cannot happen for positive payoffs).
    fn pivot(&mut self, entering: usize) -> Option<usize> {
        let w = self.width();
        let rhs = w - 1;
        let mut best: Option<usize> = None;
        for r in 0..self.rows {
            let p = self.t[r * w + entering];
            if p <= 1e-12 {
                continue;
            }
            best = Some(match best {
                None => r,
                Some(q) => {
                    if self.lex_less(r, q, entering, rhs) {
                        r
                    } else {
                        q
                    }
                }
            });
        }
        let r = best?;
        let p = self.t[r * w + entering];
        for c in 0..w {
            self.t[r * w + c] /= p;
        }
        for q in 0..self.rows {
            let f = self.t[q * w + entering];
            if q != r && f != 0.0 {
                for c in 0..w {
                    self.t[q * w + c] -= f * self.t[r * w + c];
                }
            }
        }
        Some(std::mem::replace(&mut self.basis[r], entering))
    }

    /// Row `r`'s ratio vector `(rhs, initial-basis columns) / column` is lexicographically
    /// below row `q`'s.
    fn lex_less(&self, r: usize, q: usize, column: usize, rhs: usize) -> bool {
        let w = self.width();
        let (pr, pq) = (self.t[r * w + column], self.t[q * w + column]);
        let scale = 1e-12 * (1.0 + self.t[r * w + rhs].abs().max(self.t[q * w + rhs].abs()));
        for c in std::iter::once(rhs).chain(self.initial.iter().copied()) {
            let (x, y) = (self.t[r * w + c] / pr, self.t[q * w + c] / pq);
            if x < y - scale {
                return true;
            }
            if x > y + scale {
                return false;
            }
        }
        false
    }

    /// The values of labels `labels` in the current basic solution, normalised to sum 1.
    fn strategy(&self, labels: std::ops::Range<usize>, out: &mut [f64]) {
        let w = self.width();
        out.fill(0.0);
        for (r, &l) in self.basis.iter().enumerate() {
            if labels.contains(&l) {
                out[l - labels.start] = self.t[r * w + w - 1].max(0.0);
            }
        }
        let total: f64 = out.iter().sum();
        if total > 0.0 {
            out.iter_mut().for_each(|v| *v /= total);
        }
    }
}

impl NashSolver {
    /// A solver for games with `m` rows (P's actions) and `n` columns (I's).
    pub fn new(m: usize, n: usize) -> Self {
        let labels = m + n;
        let tableau = |rows: usize, initial: std::ops::Range<usize>| Tableau {
            rows,
            t: vec![0.0; rows * (labels + 1)],
            basis: initial.clone().collect(),
            initial: initial.collect(),
        };
        Self {
            m,
            n,
            a: vec![0.0; m * n],
            b: vec![0.0; m * n],
            row_tableau: tableau(n, m..labels),
            col_tableau: tableau(m, 0..m),
            equilibrium: Equilibrium {
                row: vec![0.0; m],
                col: vec![0.0; n],
                value_p: 0.0,
                value_i: 0.0,
                pure: None,
            },
        }
    }

    /// The equilibrium of the last [`NashSolver::solve`].
    pub fn last(&self) -> &Equilibrium {
        &self.equilibrium
    }

    /// The equilibrium of the game `a` (P's payoffs), `b` (I's), both row-major `m x n`, by
    /// the module's selection rule.
    pub fn solve(&mut self, a: &[f32], b: &[f32]) -> Result<&Equilibrium, GameError> {
        let (m, n) = (self.m, self.n);
        if m == 0 || n == 0 {
            return Err(GameError::Empty { which: "Q^P" });
        }
        for (which, values) in [("Q^P", a), ("Q^I", b)] {
            if values.len() != m * n {
                return Err(GameError::Shape {
                    which,
                    len: values.len(),
                    expected: m * n,
                });
            }
            // An infinite payoff would make the shift, and so the tableaux, NaN.
            if let Some(index) = values.iter().position(|v| !v.is_finite()) {
                return Err(GameError::NotANumber { which, index });
            }
        }
        for (dst, src) in [(&mut self.a, a), (&mut self.b, b)] {
            for (d, &s) in dst.iter_mut().zip(src) {
                *d = s as f64;
            }
        }
        // 1. The pure equilibrium of largest total payoff, lowest index on ties.
        let mut best: Option<usize> = None;
        for k in 0..m * n {
            if is_pure_equilibrium(&self.a, &self.b, m, n, k / n, k % n)
                && best.is_none_or(|q| self.a[k] + self.b[k] > self.a[q] + self.b[q])
            {
                best = Some(k);
            }
        }
        let e = &mut self.equilibrium;
        if let Some(k) = best {
            let (i, j) = (k / n, k % n);
            e.row.fill(0.0);
            e.col.fill(0.0);
            e.row[i] = 1.0;
            e.col[j] = 1.0;
            e.value_p = self.a[k];
            e.value_i = self.b[k];
            e.pure = Some((i, j));
            return Ok(&self.equilibrium);
        }
        // 2. Lemke-Howson from label 0.
        self.lemke_howson(0)?;
        let (a, b, e) = (&self.a, &self.b, &mut self.equilibrium);
        let value = |p: &[f64]| -> f64 {
            let mut v = 0.0;
            for i in 0..m {
                for j in 0..n {
                    v += e.row[i] * p[i * n + j] * e.col[j];
                }
            }
            v
        };
        e.value_p = value(a);
        e.value_i = value(b);
        e.pure = None;
        Ok(&self.equilibrium)
    }

    /// Fills the tableaux for the current game (payoffs shifted to at least 1) and follows
    /// the Lemke-Howson path from dropping label `dropped` to a completely labelled pair.
    fn lemke_howson(&mut self, dropped: usize) -> Result<(), GameError> {
        let (m, n) = (self.m, self.n);
        let labels = m + n;
        let w = labels + 1;
        let shift = |p: &[f64]| 1.0 - p.iter().copied().fold(f64::INFINITY, f64::min);
        let (sa, sb) = (shift(&self.a), shift(&self.b));
        // P's tableau: row j is (Bᵀ)_j x + s_j = 1 over labels x_0..x_m, s_0..s_n.
        let rt = &mut self.row_tableau;
        rt.t.fill(0.0);
        for j in 0..n {
            for i in 0..m {
                rt.t[j * w + i] = self.b[i * n + j] + sb;
            }
            rt.t[j * w + m + j] = 1.0;
            rt.t[j * w + labels] = 1.0;
        }
        rt.basis.clear();
        rt.basis.extend(m..labels);
        // I's tableau: row i is r_i + A_i y = 1 over labels r_0..r_m, y_0..y_n.
        let ct = &mut self.col_tableau;
        ct.t.fill(0.0);
        for i in 0..m {
            ct.t[i * w + i] = 1.0;
            for j in 0..n {
                ct.t[i * w + m + j] = self.a[i * n + j] + sa;
            }
            ct.t[i * w + labels] = 1.0;
        }
        ct.basis.clear();
        ct.basis.extend(0..m);
        // Label `dropped` enters where it is a nonbasic variable: x_i (i < m) in P's tableau,
        // y_j in I's; the label that leaves enters the other tableau, until `dropped` leaves.
        let mut in_rows = dropped < m;
        let mut entering = dropped;
        for pivots in 0..MAX_PIVOTS {
            let tableau = if in_rows {
                &mut self.row_tableau
            } else {
                &mut self.col_tableau
            };
            // No positive entry in the entering column cannot happen with payoffs shifted to
            // at least 1; rounding is the only way there.
            let Some(left) = tableau.pivot(entering) else {
                return Err(GameError::NoEquilibrium { pivots });
            };
            if left == dropped {
                self.row_tableau.strategy(0..m, &mut self.equilibrium.row);
                self.col_tableau
                    .strategy(m..labels, &mut self.equilibrium.col);
                return Ok(());
            }
            entering = left;
            in_rows = !in_rows;
        }
        Err(GameError::NoEquilibrium { pivots: MAX_PIVOTS })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The best-response conditions: no pure deviation gains more than `tol`.
    fn assert_equilibrium(a: &[f64], b: &[f64], m: usize, n: usize, e: &Equilibrium) {
        let tol = 1e-9;
        let sum = |p: &[f64]| p.iter().sum::<f64>();
        assert!((sum(&e.row) - 1.0).abs() < tol && (sum(&e.col) - 1.0).abs() < tol);
        assert!(e.row.iter().chain(&e.col).all(|&p| p >= -tol));
        for i in 0..m {
            let dev: f64 = (0..n).map(|j| a[i * n + j] * e.col[j]).sum();
            assert!(
                dev <= e.value_p + tol,
                "P gains {dev} > {} by row {i}",
                e.value_p
            );
        }
        for j in 0..n {
            let dev: f64 = (0..m).map(|i| e.row[i] * b[i * n + j]).sum();
            assert!(
                dev <= e.value_i + tol,
                "I gains {dev} > {} by column {j}",
                e.value_i
            );
        }
    }

    fn solve(a: &[f64], b: &[f64], m: usize, n: usize) -> Equilibrium {
        let (fa, fb): (Vec<f32>, Vec<f32>) = (
            a.iter().map(|&v| v as f32).collect(),
            b.iter().map(|&v| v as f32).collect(),
        );
        NashSolver::new(m, n).solve(&fa, &fb).unwrap().clone()
    }

    #[test]
    fn matching_pennies_has_only_the_even_mix() {
        let a = [1.0, -1.0, -1.0, 1.0];
        let b = a.map(|v: f64| -v);
        assert!(pure_equilibria(&a, &b, 2, 2).is_empty());
        let e = solve(&a, &b, 2, 2);
        assert_eq!(e.pure, None);
        for p in e.row.iter().chain(&e.col) {
            assert!((p - 0.5).abs() < 1e-12, "{e:?}");
        }
        assert!(e.value_p.abs() < 1e-12 && e.value_i.abs() < 1e-12);
        assert_equilibrium(&a, &b, 2, 2, &e);
    }

    #[test]
    fn battle_of_the_sexes_picks_the_pure_equilibrium_by_welfare_then_index() {
        // (0,0) pays (2,1), (1,1) pays (1,2): equal welfare, so the lower index.
        let a = [2.0, 0.0, 0.0, 1.0];
        let b = [1.0, 0.0, 0.0, 2.0];
        assert_eq!(pure_equilibria(&a, &b, 2, 2), [(0, 0), (1, 1)]);
        assert_eq!(solve(&a, &b, 2, 2).pure, Some((0, 0)));
        // With (1,1) paying more in total, it wins.
        let b = [1.0, 0.0, 0.0, 3.0];
        assert_eq!(solve(&a, &b, 2, 2).pure, Some((1, 1)));
        // The mixed equilibrium Lemke-Howson finds is not used while pure ones exist, but it
        // is one: P mixes (2/3, 1/3), I (1/3, 2/3).
        let b = [1.0, 0.0, 0.0, 2.0];
        let mut s = NashSolver::new(2, 2);
        s.a.copy_from_slice(&a);
        s.b.copy_from_slice(&b);
        s.lemke_howson(0).unwrap();
        let e = &s.equilibrium;
        assert!(
            e.row[0] > 0.99 || (e.row[0] - 2.0 / 3.0).abs() < 1e-12,
            "{e:?}"
        );
    }

    #[test]
    fn a_degenerate_game_without_pure_equilibria_still_ends_at_one() {
        // Rock-paper-scissors with a tie row: P's third action is as good as its first
        // against every column (degenerate), no pure equilibrium.
        let a = [0.0, -1.0, 1.0, 1.0, 0.0, -1.0, 0.0, -1.0, 1.0];
        let b = a.map(|v: f64| -v);
        assert!(pure_equilibria(&a, &b, 3, 3).is_empty());
        let e = solve(&a, &b, 3, 3);
        assert_equilibrium(&a, &b, 3, 3, &e);
    }

    #[test]
    fn random_games_give_equilibria_by_the_best_response_conditions() {
        // 9x9 games as the learner meets them, and small integer games (many degenerate).
        let mut g = crate::rng::stream(11, crate::rng::Stream::Evaluation);
        let mut mixed = 0;
        for trial in 0..400 {
            let (m, n, integer) = if trial % 2 == 0 {
                (9, 9, false)
            } else {
                (3, 4, true)
            };
            let draw = |g: &mut crate::rng::Rng64| {
                let v = crate::rng::uniform(g, -1.0, 1.0);
                if integer { (v * 2.0).round() } else { v }
            };
            // Zero-sum-ish games rarely have pure equilibria, so Lemke-Howson runs.
            // Payoffs as the solver reads them (f32, as Q-values are).
            let f32_exact = |v: f64| v as f32 as f64;
            let a: Vec<f64> = (0..m * n).map(|_| f32_exact(draw(&mut g))).collect();
            let b: Vec<f64> = a
                .iter()
                .map(|v| f32_exact(-v + 0.3 * draw(&mut g)))
                .collect();
            let e = solve(&a, &b, m, n);
            assert_equilibrium(&a, &b, m, n, &e);
            if e.pure.is_none() {
                mixed += 1;
            }
        }
        assert!(mixed > 100, "only {mixed} games needed Lemke-Howson");
    }

    #[test]
    fn nan_payoffs_are_an_error() {
        let mut s = NashSolver::new(2, 2);
        let err = s.solve(&[0.0, f32::NAN, 0.0, 0.0], &[0.0; 4]).unwrap_err();
        assert_eq!(
            err,
            GameError::NotANumber {
                which: "Q^P",
                index: 1
            }
        );
    }
}
