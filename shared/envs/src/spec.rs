//! The five continuous tasks in one place: forward reward `r_f`, reset reward `r_r`, the reset
//! region, episode length T and start distribution p₀ of each (paper App. F.2–F.3, §6.6).
//!
//! **Common to all.** Actions are in [-1, 1]^d (clamped; a non-finite entry counts as 0).
//! Every reward is in [0, 1] and has the form
//!
//! ```text
//! r = 0.9·g(s) + 0.1·c(a),   c(a) = 1 − ‖a‖₂/√d          (rewards::with_control)
//! ```
//!
//! where `g` is the task's state score in [0, 1] and `c` is the paper's control penalty (the
//! negative norm of the action) made a score; the reward of an initial state takes `a = 0`.
//! `S_reset = {r_r > 0.7}` ([`RESET_THRESHOLD`]), so a state is in the reset region when its
//! score is above 0.78 under any action and above 0.67 under none. The paper's distances are made
//! scores by `closeness(d, L) = clip(1 − d/L, 0, 1)`. No irreversible state ends an episode: the
//! robot stays in the pit and the puck off the table until a hard reset, and every step reports
//! `GroundTruth::irreversible`. The env never truncates by itself: T is for the caller.
//!
//! **Cliff cheetah** (`cliff_cheetah`; obs 18 = qpos (x, z − 0.7, pitch, 6 hinges) + qvel (9) in
//! MuJoCo's signs; act 6; 0.05 s a step; T = 500).
//! - `stand = [cos(pitch) > 0]` (not on its back).
//! - `g_f = clip(v_x/10, 0, 1)·stand`: dm_control's scaled running speed (Tassa et al. 2018).
//! - `g_r = loc(x, 14)·stand`, `loc(x, L) = 0.75·closeness(max(|x| − 0.5, 0), 1) +
//!   0.25·closeness(|x|, L)`: the paper's −|x| made a score, dense up to the cliff edge at 14 m
//!   (`rewards::location`); `S_reset` is standing within about 0.78 m (full action) to 0.92 m
//!   (none) of the start.
//! - Irreversible: the torso is past the edge (x > 14) and 0.5 m below the platform.
//! - p₀: gym's HalfCheetah noise made uniform (App. F.3): qpos + U(±0.1) on all 9
//!   coordinates, qvel + U(±0.1).
//!
//! **Cliff walker** (`cliff_walker`; obs 18 = qpos (x, height, angle, 6 hinges) + qvel clipped
//! to ±10; act 6; 0.01 s a step; T = 500).
//! - `stand = clip(0.25h + 0.25·[h > 1.2] + 0.5·[h ≥ 0.7])`, `upright = tol(angle, ±0.75, 0.5)`
//!   (dm_control tolerance, tanh², 0.05 at the margin), `posture = stand·upright`.
//! - `g_f = clip(v_x/2, 0, 1)·posture`; `g_r = loc(x, 6)·posture`.
//! - Irreversible: past the cliff at 6 m and 0.5 m below the platform.
//! - p₀: qpos and qvel + U(±0.005) (LNT).
//!
//! **Pusher** (`pusher`; top view; obs 12 = 3 angles, 3 velocities, tip, puck and goal xy;
//! act 3, torque 2a; 0.05 s a step; T = 100).
//! - `reach = closeness(‖tip − puck‖, 1)`, `back = closeness(‖puck − start‖, 0.6)`,
//!   `home = closeness(‖q‖, 1)` (the arm's joint angles q against its straight start pose).
//! - `g_f = (2·closeness(‖puck − goal‖, 0.6) + reach)/3`, goal (0.45, 0.3).
//! - `g_r = 0.6·back + 0.4·(back·home + (1 − back)·reach)`, start (0.45, −0.3): the paper's
//!   puck-to-start distance with its arm-to-puck shaping while the puck is away, and the arm's
//!   start pose once it is back, so `S_reset` holds the puck at the start *and* the arm near its
//!   start pose (the puck at the start under a folded arm scores 0.6: outside). The paper's
//!   `(2·back + reach)/3` lets a reset end with the tip parked at the puck; LNT's forward
//!   episodes begin where resets end, and from there the forward policy learned only to hold
//!   the tip at the puck (`docs/design/tasks.md`, `docs/results.md`).
//! - Irreversible: the puck's centre left the table x ∈ [−0.3, 0.75], y ∈ [−0.6, 0.6]; it then
//!   stays where it fell and touches nothing.
//! - p₀: the arm straight along +x, angles + U(±0.02), velocities U(±0.005); the puck at the
//!   start + U(±0.05) per axis, at rest.
//!
//! **Ball in cup** (`ball_in_cup`; side view; obs 8 = cup and ball xy relative to the cup's
//! home, then their velocities; act 2, carriage force 5a; 0.02 s a step; T = 1000, dm_control's
//! 20 s).
//! - `g_f = [ball in cup]`: the ball's centre inside dm_control's target box less the ball's
//!   radius.
//! - `g_r = closeness(‖obs − obs_hanging‖, 1)`, where `obs_hanging` is the ball hanging still
//!   under the cup at rest (the paper's "negative distance to the start observation").
//! - Never irreversible.
//! - p₀: the hanging pose shifted by U(±0.02) per axis, the ball swung U(±0.02) sideways,
//!   velocities U(±0.01).
//!
//! **Peg insertion** (`peg_insertion`; side view; obs 10 = 3 angles, 3 velocities, peg bottom
//! and top xy; act 3, torque 2a; 0.05 s a step; T = 50). As in §6.6, the forward task removes
//! the peg and the reset task inserts it (LNT's code had them swapped).
//! - `in_hole = [‖bottom − goal‖ < 0.1 and bottom below the rim]`.
//! - `g_f = clip(‖bottom − goal‖/0.3, 0, 1)`: the paper's "(positive) distance from the hole".
//! - `g_r = in_hole`: the sparse insertion reward of §6.6, so `S_reset` is exactly "in the hole".
//! - Never irreversible.
//! - p₀: the peg fully in the hole, joint angles + U(±0.004), velocities U(±0.01).

/// `r_min`: `S_reset = {s : r_r(s) > 0.7}` (paper App. F.3).
pub const RESET_THRESHOLD: f32 = 0.7;
