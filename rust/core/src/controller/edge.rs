//! Rolling off an edge or a curb as an explicit state machine, like
//! [`super::JumpState`]: ground → (push → tuck → brace | fall) → landed →
//! ground. Every transition is driven by measured state — the contact
//! estimate, the hips' pose, how far the body has fallen since lift-off (the
//! accelerometer, integrated twice), the body's pitch rate and the legs' swing
//! — not by time since lift-off.

use super::jump::JumpConfig;
use crate::fivebar::FiveBar;
use crate::math::sqrt;
use crate::robot::RobotParams;

/// Phase of an unplanned flight (a wheel rolled off something).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeState {
    /// On the ground and settled: a lift-off now is an edge.
    Ground,
    /// On the ground again after a flight, not yet settled: a lift-off now is
    /// the landing's bounce, which gets no push.
    Landed,
    /// Rolled off slowly: legs swung back, the wheels pressing on the edge's
    /// corner, which throws the robot forward so the overhanging rear clears it.
    Push,
    /// Pushed off: legs swinging forward to the tuck pose, which turns the
    /// body back toward level.
    Tuck,
    /// Tucked, until touchdown: legs square to the body (but never far ahead
    /// of the centre of mass), the wheels as reaction wheels on pitch.
    Brace,
    /// Rolled off fast enough to clear the edge (or bounced): legs long and
    /// forward, waiting for touchdown; the wheels as reaction wheels on pitch
    /// from `JumpConfig::air_pitch_start_s` after lift-off. Rolled off slower
    /// than the push's window, a step down ([`EdgeMachine::stepping_down`]):
    /// legs straight down and longest.
    Fall,
}

/// What moves the edge machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EdgeEvent {
    /// Both wheels left the ground at a speed that calls for the push.
    LiftOffSlow,
    /// Both wheels left the ground at any other speed.
    LiftOff,
    /// The push is done: the hips are at the push pose and the flight has
    /// lasted `JumpConfig::push_s`.
    Pushed,
    /// The hips reached the tuck pose.
    Tucked,
    /// A wheel is on the ground again.
    TouchedDown,
    /// pushguard: pushing at the corner, the body rose ([`EdgeConfig::push_guard_rise_m`]):
    /// the wheels never left the ground, the flight was none (and no push).
    FalseLiftOff,
    /// Landed after an edge push, the body has been in free fall for
    /// `EdgeConfig::relift_free_fall_s`: the touchdown was none (the rear
    /// bumper grazing the edge's face in the tuck, and the legs' swing read
    /// as support).
    StillFalling,
    /// Body and legs have been still for long enough.
    Settled,
    /// Not balancing: nothing of this applies.
    Abort,
    /// A jump is under way: its flight is the jump machine's, its landing ends
    /// like a fall's.
    Jumping,
}

impl EdgeState {
    /// All states, in telemetry-code order.
    pub const ALL: [EdgeState; 6] =
        [EdgeState::Ground, EdgeState::Landed, EdgeState::Push, EdgeState::Tuck, EdgeState::Brace, EdgeState::Fall];

    /// Stable name, for logs and Python.
    pub const fn name(self) -> &'static str {
        match self {
            EdgeState::Ground => "Ground",
            EdgeState::Landed => "Landed",
            EdgeState::Push => "Push",
            EdgeState::Tuck => "Tuck",
            EdgeState::Brace => "Brace",
            EdgeState::Fall => "Fall",
        }
    }

    /// Numeric code (index in [`EdgeState::ALL`]).
    pub const fn code(self) -> u8 {
        match self {
            EdgeState::Ground => 0,
            EdgeState::Landed => 1,
            EdgeState::Push => 2,
            EdgeState::Tuck => 3,
            EdgeState::Brace => 4,
            EdgeState::Fall => 5,
        }
    }

    /// The state after `event`; events that do not apply change nothing.
    pub const fn on(self, event: EdgeEvent) -> EdgeState {
        use EdgeEvent as E;
        use EdgeState as S;
        match (self, event) {
            (_, E::Abort) => S::Ground,
            (_, E::Jumping) => S::Landed,
            (S::Ground, E::LiftOffSlow) => S::Push,
            (S::Ground, E::LiftOff) => S::Fall,
            // A lift-off soon after a landing is its bounce: no push.
            (S::Landed, E::LiftOffSlow | E::LiftOff) => S::Fall,
            (S::Landed, E::Settled) => S::Ground,
            (S::Push, E::Pushed) => S::Tuck,
            (S::Tuck, E::Tucked) => S::Brace,
            // Pressing on the corner the wheels read as grounded: the contact
            // estimate is held airborne there (`EdgeMachine::at_corner`), so a
            // touchdown in Push is a landing below the edge (a curb).
            (S::Push | S::Tuck | S::Brace | S::Fall, E::TouchedDown) => S::Landed,
            (S::Push, E::FalseLiftOff) => S::Landed,
            // Back in the air: braced, where support read in free fall is held off.
            (S::Landed, E::StillFalling) => S::Brace,
            (s, _) => s,
        }
    }

    /// In an unplanned flight (the wheels' support means nothing for travel).
    pub const fn in_flight(self) -> bool {
        matches!(self, EdgeState::Push | EdgeState::Tuck | EdgeState::Brace | EdgeState::Fall)
    }

    /// The edge push's phases, whose legs and wheels follow the push's laws.
    pub const fn pushing_off(self) -> bool {
        matches!(self, EdgeState::Push | EdgeState::Tuck | EdgeState::Brace)
    }

    /// The hips follow joint-angle targets (push and tuck poses, set by the
    /// joint stops) rather than the virtual-leg law.
    pub const fn hip_targets(self) -> bool {
        matches!(self, EdgeState::Push | EdgeState::Tuck)
    }
}

/// Thresholds of the edge machine's measured transitions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeConfig {
    /// The push is done once both hips of both legs are within this of the push
    /// pose (rad) ...
    pub push_reached_rad: f32,
    /// ... and the flight has lasted `JumpConfig::push_s`. The push's length
    /// stays a time: after the kick off the corner the robot is in ballistic
    /// flight, turning nose-up at the rate the kick gave it, and what the tuck
    /// must meet is how far it has turned by then. The fall measured by the
    /// accelerometer (0.084 / 0.074 / 0.055 m at 0.15 s at 0.5 / 0.6 / 0.7 m/s:
    /// the kick lifts the IMU by different amounts) or a pitch threshold
    /// (44 / 39 / 35 deg) as the trigger each lost the 0.5-0.6 m/s landings
    /// off 0.5 and 1 m (measured on seed 0).
    /// For the first this much of the fall (m) the wheels pressing on the edge's
    /// corner are no landing (the contact estimate is held airborne); below it,
    /// ground under the wheels is a landing, also during the push (a curb).
    pub corner_depth_m: f32,
    /// Longest push (s): a safety bound (a fall the accelerometer misses), not
    /// the timing.
    pub push_max_s: f32,
    /// The tuck is reached once every hip is within this of the tuck pose (rad).
    pub tuck_reached_rad: f32,
    /// Longest tuck (s), a safety bound like `push_max_s`.
    pub tuck_max_s: f32,
    /// Settled: body pitch rate below this (rad/s) ...
    pub settle_pitch_rate_rad_s: f32,
    /// ... each leg's swing rate below this (rad/s) ...
    pub settle_leg_rate_rad_s: f32,
    /// ... each leg's length rate below this (m/s) ...
    pub settle_leg_length_rate_m_s: f32,
    /// ... continuously for this long (s): longer than the legs' rebound after
    /// a touchdown takes to come (its lift-off is a bounce, no edge).
    pub settle_s: f32,
    /// Braced, the contact estimate is held airborne while the body's
    /// vertical specific force (accelerometer, low-passed by `free_fall_filter_s`)
    /// is below this fraction of g: a wheel on the ground holds the body up
    /// (≥ 1 g standing, several g at a touchdown), while in the air the legs'
    /// swing and length loops read as support on the hips (the smaller variant
    /// robot: 34-61 N on one leg in the brace, against its 9 N touchdown
    /// threshold, 0.12 s before it landed; the body's specific force then
    /// -0.7 to +1.6 m/s² averaged over 10 ms). With it the smaller variant's
    /// 0.5 m/s drops off 0.3 and 0.5 m land at seed 0 (before: both fell).
    pub free_fall_fraction: f32,
    /// Time constant of that low-pass (s): a touchdown's 9-13 g passes it in a
    /// period (2 ms), a jolt of up to 2.5 g for a period does not. (0.02 s, which
    /// also rides out the tuck's ±5 g, lost the smaller variant's seed-0 landings
    /// again.)
    pub free_fall_filter_s: f32,
    /// For this long after an edge lift-off (s) a steep pitch is no fall (the
    /// tip detector waits for the landing): longer than the fall from 1.5 m
    /// (0.55 s), short enough that a robot lying with its wheels in the air
    /// (a flight the contact estimate never ends) is still seen as fallen.
    pub tip_grace_s: f32,
    /// The push's hip stiffness is `JumpConfig::push_kp` up to this roll-off
    /// speed (m/s) and falls linearly from there to nothing at
    /// `push_clear_speed_m_s`: the push exists to give the robot the forward
    /// speed it lacks for the rear overhang to pass the edge before the body
    /// has fallen to it, which it has on its own from ~0.75-0.8 m/s, and the
    /// nose-up spin the push leaves grows with its strength and has to be
    /// carried through the whole fall (the reaction wheels take out only part
    /// of it). With the full push at every speed of the window, off 1 m at
    /// 0.65 / 0.7 m/s the spin ran on to 37-55 deg nose-up at touchdown (0/6,
    /// 0/6; off 0.5 m at 0.65 m/s 0/6); a constant softer push (kp 12 instead of
    /// 40, seeds 0-1) lands 0.7 m/s off 1 m but lets the bumper strike the edge
    /// at 0.65 m/s. Measured (6 seeds, realistic plant): with this ramp off
    /// 1 m at 0.6 / 0.65 / 0.7 m/s 6/6, 5/6, 5/6; the 0.5 m/s cells unchanged.
    pub push_full_speed_m_s: f32,
    /// See `push_full_speed_m_s` (m/s).
    pub push_clear_speed_m_s: f32,
    /// The push's stiffness never falls below this share of `JumpConfig::push_kp`
    /// (a roll-off read faster than the window's end by the filtered speed while the
    /// instantaneous one, which decides the push, is inside it).
    pub push_min_strength: f32,
    /// The roll-off speed of `push_full_speed_m_s` is the speed estimate on the
    /// ground low-passed with this time constant (s), held from the lift-off:
    /// the estimate rises as the wheels tip over the corner (off 0.3 m at
    /// 0.65 m/s, seeds 0-2: 0.670 / 0.712 / 0.690 m/s at the lift-off against
    /// 0.664-0.673 m/s 20-60 ms before it and a true 0.662-0.668 m/s), which
    /// put the 0.65 m/s roll-offs at the 0.7 m/s ones' strength on some seeds.
    pub push_speed_filter_s: f32,
    /// Landed after an edge push, a body in free fall (the low-passed specific
    /// force of `free_fall_fraction`) this long (s) is still in the air, whatever
    /// the wheels' support reads: the machine goes back to Brace. Off 1 m at
    /// 0.5 m/s the rear bumper grazes the edge's face in the tuck (26-36 ms,
    /// up to +2.3 g on the body) and the legs' swing reads 12-45 N of support
    /// on a wheel in the air, so the tuck "landed" 0.28 s above the floor on
    /// every seed, and the balance law, not the brace, flew the fall (body
    /// specific force -0.2...+0.1 m/s^2 from 50 ms after the graze to the
    /// touchdown): 4/12 seeds failed. A real landing holds the body up (>= 1 g
    /// on average, several g at the impact): 30 ms below 0.5 g on the ground
    /// is a wheel that left it.
    pub relift_free_fall_s: f32,
    /// ... within this long of the touchdown (s): off 1 m the false landing's
    /// free fall has lasted `relift_free_fall_s` 36-48 ms after it; a curb's
    /// real landing and the bounce after it (0.10 m at 0.4 m/s, read as a push:
    /// free fall 134 ms after the touchdown) are the landing's to ride out
    /// (braced there, 2 of 6 seeds lost it).
    pub relift_window_s: f32,
    /// curbstep (#17): slow roll-offs step down ([`EdgeMachine::stepping_down`]);
    /// off, they fall as the fast ones do (`Fall`, `JumpConfig::fall_theta_rad`
    /// and `fall_l0_m`), and the instantaneous speed decides the push.
    pub step_down: bool,
    /// Stepping down (a roll-off slower than the push's window), the legs'
    /// angle target (rad from the world vertical, negative = wheels ahead).
    /// Rolling off a curb slowly the axles land only 7.6-10.4 cm past its face
    /// (0.15 m at 0.2-0.3 m/s), and the rear shanks, which run from the axles
    /// up and back to the rear knees, must pass above the corner: legs straight
    /// down keep them steep; `JumpConfig::fall_theta_rad` (-0.6, wheels ahead)
    /// swings them flatter (with it and `fall_l0_m`: 0/6 seeds at 0.3 m/s
    /// without body contact). Measured (0.15 m curb, 6 seeds, with
    /// `step_down_l0_fraction` and `step_down_length_gain`): 0.0 → 6/6 at 0.3
    /// and 0.4 m/s; 0.2 → 5/6 at 0.3; -0.2 (legs at 0.26 m) → 3/6.
    pub step_down_theta_rad: f32,
    /// Stepping down, the leg length target as a share of the gain schedule's
    /// range (1 = its longest leg): the longer the legs at touchdown, the
    /// higher the rear knees stay above the curb's top through the landing's
    /// 2-4 cm of compression. Measured at 0.3 m/s (θ 0.1): 1.0 → 6/6,
    /// 0.9375 (the fall's `JumpConfig::fall_l0_m`) → 1/6-4/6, 0.85 → 0/6.
    pub step_down_l0_fraction: f32,
    /// Stepping down, the air leg-length loop's gains (`JumpConfig::flight_kp`
    /// and `flight_kd`) times this: the fall from a curb lasts 0.09-0.1 s, and
    /// the reach must be done before the touchdown (at 1× the legs reach only
    /// 0.25 m of the 0.27 m asked).
    pub step_down_length_gain: f32,
    /// curbstep (#17): rolling slowly on settled ground (below the push's
    /// window), both wheels' support below this share of the static wheel load
    /// is the wheels tipping over an edge's corner: the legs reach down already
    /// ([`EdgeMachine::reaching_down`]), pressing the wheels on the corner while
    /// they roll round it, which lifts the body and throws it forward before
    /// the lift-off (its normal points up and forward there). Off a 0.15 m curb
    /// at 0.2 m/s the support falls from the static 22 N per wheel over the
    /// 0.13 s before the lift-off is seen. Measured (6 seeds unless said): 0.5
    /// (40 ms before the lift-off) → no change (body contact 46-50 ms, seeds
    /// 0-2); 0.7 → 22-30 ms; 0.8 → 8-30 ms; 0.9 → 5/6 without body contact
    /// (0/6 without the early reach), with the gates below and `tip_hold_s`
    /// 6/6 (seeds 6-11: 5/6; 0.3 m/s 3/6 → 6/6 there).
    pub tip_support_fraction: f32,
    /// ... and rolling at least this fast (m/s, the low-passed ground speed): a
    /// robot standing or creeping (a push, a leg-length change unloading the
    /// wheels) is not rolling over an edge.
    pub tip_min_speed_m_s: f32,
    /// ... and both wheels accelerating downward faster than this (m/s², the
    /// contact estimate's wheel acceleration, up +) ...
    pub tip_wheel_accel_m_s2: f32,
    /// ... within this of each other (m/s²): off an edge square to the path
    /// both wheels fall together (0.15 m curb at 0.2 m/s: −1.0 / −1.0 m/s² as
    /// the support passes 0.9), over a bump under one wheel that wheel drops
    /// alone (s07b: −13 m/s² against the other's −1.1 to −1.3 while both
    /// supports are below 0.9; reaching down there rolled the body 2.6-2.9°
    /// over the bumps against the scenario's 2°).
    pub tip_wheel_accel_spread_m_s2: f32,
    /// Once seen, the tipping holds this long (s) on the ground (the legs'
    /// reach itself loads the wheels again, which ended it and stalled the
    /// reach 2-3 times per corner: 3/6 seeds at 0.2 m/s); a lift-off within it
    /// is the step down.
    pub tip_hold_s: f32,
    /// The tipping is seen once its conditions have held this long (s): over
    /// bumps the wheels' accelerations swing by ±3-11 m/s² within a few
    /// periods and met them for single periods (the default campaign's s07b,
    /// samples 25 and 29: the reach rolled the body 2.08° against 2°); off a
    /// curb's corner they build up smoothly over ~0.1 s.
    pub tip_confirm_s: f32,
    /// stragglers (#17): ... and the two legs' lengths within this of each other
    /// (m): off an edge square to the path both wheels stand level (|ΔL0| at the
    /// tipping 0.3-1.8 mm, s20b/c/e/f/g seeds 0-2), on the flat ≤ 1.3 mm (s07b
    /// campaign robots 10 59 162 178 188); over a bump under one wheel the roll
    /// loop holds the body level on legs that differ by the bump's height (s07b
    /// sample 188: 18 mm, its wheels falling −1.6/−0.4 m/s² on a light robot's
    /// supports of 0.85: the reach rolled the body 2.67° against 2° and unloaded
    /// a wheel into an off-ground false positive).
    pub tip_leg_spread_m: f32,
    /// pushguard: pushing at the corner (the contact estimate held airborne), a
    /// body risen this far (m) above its height at the lift-off stands on the
    /// ground: the lift-off was false and the push ends as a touchdown. Over a
    /// bump the push's legs, swinging back with the wheels still on the floor,
    /// lift the body (s07b sample 152 of the default campaign, lift-off read
    /// below 9 N: 10 mm up 40 ms after the false lift-off, 22 mm at 60 ms, the
    /// push ran its 0.156 s, the touchdown came late and the robot fell); off
    /// an edge's corner it falls (0.3-1 m at 0.5 m/s: 5 mm down at 20-40 ms,
    /// 11 mm at 60 ms, truth).
    pub push_guard_rise_m: f32,
}

impl EdgeConfig {
    /// The thresholds the drop and curb sweep was run with.
    pub const DEFAULT: EdgeConfig = EdgeConfig {
        push_reached_rad: 0.15,
        corner_depth_m: 0.02,
        push_max_s: 0.25,
        tuck_reached_rad: 0.15,
        tuck_max_s: 0.15,
        settle_pitch_rate_rad_s: 0.5,
        settle_leg_rate_rad_s: 1.0,
        settle_leg_length_rate_m_s: 0.1,
        settle_s: 0.1,
        free_fall_fraction: 0.5,
        free_fall_filter_s: 0.01,
        tip_grace_s: 0.6,
        push_full_speed_m_s: 0.5,
        push_clear_speed_m_s: 0.8,
        push_min_strength: 0.2,
        push_speed_filter_s: 0.1,
        relift_free_fall_s: 0.03,
        relift_window_s: 0.08,
        step_down: true,
        step_down_theta_rad: 0.0,
        step_down_l0_fraction: 1.0,
        step_down_length_gain: 3.0,
        tip_support_fraction: 0.9,
        tip_min_speed_m_s: 0.1,
        tip_wheel_accel_m_s2: -0.5,
        tip_wheel_accel_spread_m_s2: 2.0,
        tip_hold_s: 0.15,
        tip_confirm_s: 0.01,
        tip_leg_spread_m: 0.006, // stragglers (#17)
        push_guard_rise_m: 0.01,
    };
}

/// The edge push's and tuck's hip angles (φ1, φ4) on a robot, derived from its
/// five-bar and its gain schedule's leg-length range.
///
/// They were tuned on the reference robot as hip angles ([`pose::TUNED_PUSH_PHI_RAD`],
/// [`pose::TUNED_TUCK_PHI_RAD`]); what they mean is a leg pose: the push holds the
/// virtual leg at L0 0.212 m (64 % of the way up the 0.11-0.27 m range) and
/// φ0 2.052 rad (0.48 rad behind the body's vertical, the rear thigh near its
/// stop), the tuck at 0.237 m (80 %) and φ0 1.257 rad (0.31 rad ahead). A robot
/// gets the same leg poses — the leg length at the same place in its own range,
/// the same angle to the body — through its own inverse kinematics. Written as
/// the tuned angles moved by the difference between the robot's and the
/// reference five-bar's inverse kinematics of that pose, the reference robot
/// gets its tuned angles back to the bit (the difference is exactly 0), any
/// other robot the same pose up to the tuned angles' 3-decimal rounding (1e-6 rad).
/// A pose the robot's legs cannot reach keeps the tuned angles (robot build
/// checks the leg range against the workspace, so this does not happen for a
/// validated robot).
pub fn edge_hip_poses(five_bar: &FiveBar, l0_min_m: f32, l0_max_m: f32) -> ([f32; 2], [f32; 2]) {
    let moved = |tuned: [f32; 2], l0_fraction: f32, phi0_rad: f32| {
        let l0_m = l0_min_m + l0_fraction * (l0_max_m - l0_min_m);
        let tuned_l0_m = pose::TUNED_L0_MIN_M + l0_fraction * (pose::TUNED_L0_MAX_M - pose::TUNED_L0_MIN_M);
        match (five_bar.inverse(l0_m, phi0_rad), pose::TUNED_FIVE_BAR.inverse(tuned_l0_m, phi0_rad)) {
            (Ok((p1, p4)), Ok((t1, t4))) => [tuned[0] + (p1 - t1), tuned[1] + (p4 - t4)],
            _ => tuned,
        }
    };
    (
        moved(pose::TUNED_PUSH_PHI_RAD, pose::PUSH_L0_FRACTION, pose::PUSH_PHI0_RAD),
        moved(pose::TUNED_TUCK_PHI_RAD, pose::TUCK_L0_FRACTION, pose::TUCK_PHI0_RAD),
    )
}

/// The reference robot the push and tuck were tuned on, and the leg poses its
/// tuned hip angles give (its forward kinematics of them, f32).
pub mod pose {
    use crate::fivebar::FiveBar;

    /// The reference robot's legs as its robot constants hold them (m).
    pub const TUNED_FIVE_BAR: FiveBar =
        FiveBar { l1_m: 0.10999958, l2_m: 0.17999962, l3_m: 0.17999962, l4_m: 0.10999958, l5_m: 0.09 };
    /// The reference robot's standing leg (m), as its robot constants hold it.
    pub const TUNED_STANDING_L0_M: f32 = 0.18;
    /// The reference robot's wheel radius (m).
    pub const TUNED_WHEEL_RADIUS_M: f32 = 0.05;
    /// The reference robot's whole mass (kg).
    pub const TUNED_TOTAL_MASS_KG: f32 = 4.635;
    /// The gravity the push was tuned in (m/s²).
    pub const TUNED_GRAVITY_M_S2: f32 = 9.81;
    /// The reference robot's wheel motor no-load speed at the wheel (rad/s).
    pub const TUNED_WHEEL_NO_LOAD_SPEED_RAD_S: f32 = 50.474_922;
    /// The reference robot's gain-schedule leg range (m).
    pub const TUNED_L0_MIN_M: f32 = 0.11;
    /// See `TUNED_L0_MIN_M`.
    pub const TUNED_L0_MAX_M: f32 = 0.27;
    /// Push hip angles as tuned (rad): rear thigh back near its stop, front thigh down.
    pub const TUNED_PUSH_PHI_RAD: [f32; 2] = [2.987, 1.405];
    /// Tuck hip angles as tuned (rad): legs swung forward.
    pub const TUNED_TUCK_PHI_RAD: [f32; 2] = [1.737, 0.555];
    /// The push's L0 (0.212285 m) as a place in the tuned range.
    pub const PUSH_L0_FRACTION: f32 = (0.212_285 - TUNED_L0_MIN_M) / (TUNED_L0_MAX_M - TUNED_L0_MIN_M);
    /// The push's virtual-leg angle φ0 (rad; π/2 is square to the hip line).
    pub const PUSH_PHI0_RAD: f32 = 2.051_929;
    /// The tuck's L0 (0.237380 m) as a place in the tuned range.
    pub const TUCK_L0_FRACTION: f32 = (0.237_380 - TUNED_L0_MIN_M) / (TUNED_L0_MAX_M - TUNED_L0_MIN_M);
    /// The tuck's φ0 (rad).
    pub const TUCK_PHI0_RAD: f32 = 1.256_658;
}

/// How the edge push's timing, speed window and gains follow the robot: the
/// reference robot's tuning ([`JumpConfig`]'s push fields, [`EdgeConfig`]'s
/// bounds) rescaled by the fall's time and the body's pitch inertia, so a
/// geometrically similar robot makes the same motion on its own scale.
///
/// - Time: what the push and tuck must meet is the fall of the body to the
///   edge's height, i.e. through its hip height h = standing L0 + wheel radius,
///   which takes t_f = √(2h/g) (0.217 s on the reference robot: the push's
///   0.15 s is 0.69 t_f). Every phase time scales with t_f.
/// - Speed: the push is for roll-off speeds at which the rear overhang (∝ h)
///   does not pass the edge within t_f on its own: the window scales as h / t_f
///   (∝ √(g·h), a Froude scaling), and so do the speeds between which the
///   push's stiffness falls off (`EdgeConfig::push_full_speed_m_s`); the
///   low-pass on the roll-off speed scales with t_f.
/// - Hip stiffness: pushing, the legs hold the body's weight on the corner
///   (torque ∝ M·g·h per rad of pose error), and their swing to the tuck pose in
///   a time ∝ t_f asks torque ∝ I/t_f² with I ∝ M·h², again ∝ M·g·h: stiffness ∝
///   M·g·h, damping ∝ stiffness × t_f.
/// - Brace (reaction wheels on pitch): I·θ̈ = −2·τ with I ∝ M·h²; the same
///   pitch motion on the time scale t_f takes kp ∝ I/t_f² (∝ M·g·h, as the hips)
///   and kd ∝ I/t_f.
/// - The wheel-speed bound of the reaction torque is a fraction of the wheel
///   motor's no-load speed.
///
/// Every ratio is exactly 1 for the reference robot (its constants are the
/// `pose::TUNED_*` ones), so its behaviour is as tuned to the bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeScale {
    /// Phase times' ratio, t_f / t_f of the reference robot.
    pub time: f32,
    /// Roll-off speeds' ratio, (h / t_f) / (h / t_f) of the reference robot.
    pub speed: f32,
    /// Hip stiffness and brace kp ratio, M·g·h / (M·g·h) of the reference robot.
    pub stiffness: f32,
    /// Hip damping and brace kd ratio: `stiffness` × `time`.
    pub damping: f32,
    /// Wheel-speed bound ratio: the wheel motors' no-load speeds.
    pub wheel_speed: f32,
}

impl EdgeScale {
    /// The ratios of `robot` against the reference robot the push was tuned on
    /// (1 where a constant is not finite and positive).
    pub fn of(robot: &RobotParams) -> EdgeScale {
        let ratio = |own: f32, tuned: f32| {
            let r = own / tuned;
            if r.is_finite() && r > 0.0 {
                r
            } else {
                1.0
            }
        };
        let height =
            ratio(robot.standing_l0_m + robot.wheel_radius_m, pose::TUNED_STANDING_L0_M + pose::TUNED_WHEEL_RADIUS_M);
        let gravity = ratio(robot.gravity_m_s2, pose::TUNED_GRAVITY_M_S2);
        let mass = ratio(robot.total_mass_kg, pose::TUNED_TOTAL_MASS_KG);
        // t_f = √(2h/g)
        let time = sqrt(height / gravity);
        let stiffness = mass * gravity * height;
        EdgeScale {
            time,
            speed: height / time,
            stiffness,
            damping: stiffness * time,
            wheel_speed: ratio(robot.wheel_no_load_speed_rad_s, pose::TUNED_WHEEL_NO_LOAD_SPEED_RAD_S),
        }
    }

    /// `jc` (the reference robot's push tuning) with its edge push's timing,
    /// speed window, hip gains and brace gains on this scale; the poses (hip
    /// angles, leg angles) are set elsewhere ([`edge_hip_poses`]) or are angles.
    pub fn push(&self, jc: JumpConfig) -> JumpConfig {
        JumpConfig {
            push_min_speed_m_s: jc.push_min_speed_m_s * self.speed,
            push_max_speed_m_s: jc.push_max_speed_m_s * self.speed,
            push_min_ground_s: jc.push_min_ground_s * self.time,
            push_s: jc.push_s * self.time,
            tuck_ramp_s: jc.tuck_ramp_s * self.time,
            air_pitch_start_s: jc.air_pitch_start_s * self.time,
            push_kp: jc.push_kp * self.stiffness,
            push_kd: jc.push_kd * self.damping,
            air_pitch_kp_nm_rad: jc.air_pitch_kp_nm_rad * self.stiffness,
            air_pitch_kd_nm_s_rad: jc.air_pitch_kd_nm_s_rad * self.damping,
            air_wheel_max_rad_s: jc.air_wheel_max_rad_s * self.wheel_speed,
            ..jc
        }
    }

    /// `cfg` with its safety bounds on time, its corner depth and the push
    /// strength's speeds and filter on this scale (the pose tolerances are
    /// angles, the stillness thresholds stay).
    pub fn machine(&self, cfg: EdgeConfig) -> EdgeConfig {
        let height = self.speed * self.time;
        EdgeConfig {
            corner_depth_m: cfg.corner_depth_m * height,
            push_full_speed_m_s: cfg.push_full_speed_m_s * self.speed,
            push_clear_speed_m_s: cfg.push_clear_speed_m_s * self.speed,
            push_speed_filter_s: cfg.push_speed_filter_s * self.time,
            push_max_s: cfg.push_max_s * self.time,
            tuck_max_s: cfg.tuck_max_s * self.time,
            tip_grace_s: cfg.tip_grace_s * self.time,
            relift_free_fall_s: cfg.relift_free_fall_s * self.time,
            relift_window_s: cfg.relift_window_s * self.time,
            tip_min_speed_m_s: cfg.tip_min_speed_m_s * self.speed,
            tip_hold_s: cfg.tip_hold_s * self.time,
            tip_confirm_s: cfg.tip_confirm_s * self.time,
            push_guard_rise_m: cfg.push_guard_rise_m * height,
            ..cfg
        }
    }
}

/// What the edge machine reads in one period.
#[derive(Clone, Copy, Debug)]
pub struct EdgeInput {
    /// Balancing, and no jump under way.
    pub active: bool,
    /// A jump is under way.
    pub jumping: bool,
    /// No wheel on the ground (the contact estimate).
    pub airborne: bool,
    /// Forward speed estimate (m/s).
    pub speed_m_s: f32,
    /// Largest distance of any hip from the push pose (rad).
    pub push_pose_err_rad: f32,
    /// Largest distance of any hip from the tuck pose (rad).
    pub tuck_pose_err_rad: f32,
    /// Body vertical acceleration, gravity removed (m/s², up +): −g in free fall.
    pub accel_up_m_s2: f32,
    /// Gravity (m/s²), for the free-fall test.
    pub gravity_m_s2: f32,
    /// Body pitch rate (rad/s).
    pub pitch_rate_rad_s: f32,
    /// Larger of the two legs' |θ̇| (rad/s).
    pub leg_rate_rad_s: f32,
    /// Larger of the two legs' |L̇0| (m/s).
    pub leg_length_rate_m_s: f32,
    /// curbstep (#17): the larger of the two wheels' support estimates as a
    /// share of the static wheel load (half the robot's weight); ~0.95 standing.
    pub support_fraction: f32,
    /// curbstep (#17): each wheel's vertical acceleration (m/s², up +), the
    /// contact estimate's.
    pub wheel_accel_up_m_s2: [f32; 2],
    /// curbstep (#17): a controlled sit-down (or a gait that lowers the body
    /// on purpose) is under way: wheels unloading mean nothing of an edge.
    pub lowering: bool,
    /// stragglers (#17): |L0 left − L0 right| (m).
    pub leg_length_spread_m: f32,
    /// curbstep (#17): a roll-off whose ground speed (low-passed with
    /// `EdgeConfig::push_speed_filter_s`) is below this (m/s, the push's window
    /// starts here) is a step down: no push, whatever the instantaneous
    /// estimate reads as the wheels tip over the corner (it rises by up to
    /// 0.13 m/s there: 0.2 → 0.33 m/s), and in the fall the legs reach down.
    pub step_down_below_m_s: f32,
    /// This period (s).
    pub dt_s: f32,
}

/// curbstep (#17): both wheels accelerating down, together (see
/// [`EdgeConfig::tip_wheel_accel_spread_m_s2`]).
fn wheels_falling_together(cfg: &EdgeConfig, [a0, a1]: [f32; 2]) -> bool {
    a0 < cfg.tip_wheel_accel_m_s2 && a1 < cfg.tip_wheel_accel_m_s2 && (a0 - a1).abs() < cfg.tip_wheel_accel_spread_m_s2
}

/// The edge machine with its clocks: time in the current state and how long
/// the robot has been still.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeMachine {
    state: EdgeState,
    /// Time in `state` (s).
    state_s: f32,
    /// Time since lift-off (s), for the reaction wheels' and push's schedules.
    flight_s: f32,
    /// How long body and legs have been still (s).
    still_s: f32,
    /// Vertical velocity since lift-off (m/s, up +), from the accelerometer.
    fall_v_m_s: f32,
    /// How far the body has fallen since lift-off (m, down +).
    fall_m: f32,
    /// The body's vertical specific force, low-passed (m/s², up +; g at rest).
    support_accel_m_s2: f32,
    /// That specific force is below `free_fall_fraction` of g.
    free_fall: bool,
    /// The forward speed estimate at the flight's lift-off (m/s).
    liftoff_speed_m_s: f32,
    /// The speed estimate on the ground, low-passed (m/s).
    ground_speed_m_s: f32,
    /// How long the body's specific force has been below `free_fall_fraction` of g (s).
    free_fall_s: f32,
    /// This flight (and its bounces, until settled) began with the edge push.
    pushed: bool,
    /// This flight began as a slow roll-off from settled ground (a step down).
    stepping: bool,
    /// On settled ground, rolling slowly, the wheels losing their support (see
    /// [`EdgeConfig::tip_support_fraction`]).
    tipping: bool,
    /// Time since the tipping was seen (s).
    tip_s: f32,
    /// How long the tipping's conditions have held (s).
    tip_seen_s: f32,
}

impl Default for EdgeMachine {
    fn default() -> Self {
        EdgeMachine {
            state: EdgeState::Ground,
            state_s: 0.0,
            flight_s: 0.0,
            still_s: 0.0,
            fall_v_m_s: 0.0,
            fall_m: 0.0,
            support_accel_m_s2: crate::gains::ROBOT.gravity_m_s2,
            free_fall: false,
            liftoff_speed_m_s: 0.0,
            ground_speed_m_s: 0.0,
            free_fall_s: 0.0,
            pushed: false,
            stepping: false,
            tipping: false,
            tip_s: 0.0,
            tip_seen_s: 0.0,
        }
    }
}

/// Cap on the clocks (s): they only need to pass the thresholds.
const CLOCK_CAP_S: f32 = 10.0;
/// Bound on the fall estimate's speed (m/s) and depth (m): far beyond any
/// fall the robot survives; it keeps a drifting accelerometer finite.
const FALL_SPEED_CAP_M_S: f32 = 100.0;

impl EdgeMachine {
    /// The current phase.
    pub fn state(&self) -> EdgeState {
        self.state
    }

    /// Time in the current phase (s).
    pub fn state_s(&self) -> f32 {
        self.state_s
    }

    /// Time since the lift-off (s); 0 on the ground.
    pub fn flight_s(&self) -> f32 {
        self.flight_s
    }

    /// The forward speed estimate at the current flight's lift-off (m/s).
    pub fn liftoff_speed_m_s(&self) -> f32 {
        self.liftoff_speed_m_s
    }

    /// The push's share of its full hip stiffness for this flight's roll-off
    /// speed (see [`EdgeConfig::push_full_speed_m_s`]).
    pub fn push_strength(&self, cfg: &EdgeConfig) -> f32 {
        let span = cfg.push_clear_speed_m_s - cfg.push_full_speed_m_s;
        if !(span > 0.0) {
            return 1.0;
        }
        let f = (cfg.push_clear_speed_m_s - self.liftoff_speed_m_s) / span;
        if f.is_finite() {
            f.clamp(cfg.push_min_strength, 1.0)
        } else {
            1.0
        }
    }

    /// curbstep (#17): the ground speed is that of a step down (see
    /// [`EdgeInput::step_down_below_m_s`]); rolling backward, not.
    fn slow_roll_off(&self, x: &EdgeInput) -> bool {
        (0.0..x.step_down_below_m_s).contains(&self.ground_speed_m_s)
    }

    /// curbstep (#17): the legs reach down: the wheels tipping over an edge's
    /// corner at a slow roll ([`EdgeConfig::tip_support_fraction`]), or falling
    /// from it ([`Self::stepping_down`]).
    pub fn reaching_down(&self) -> bool {
        self.tipping || self.stepping_down()
    }

    /// curbstep (#17): falling after a slow roll-off from settled ground: the
    /// legs reach down and forward ([`EdgeConfig::step_down_theta_rad`]).
    pub fn stepping_down(&self) -> bool {
        self.state == EdgeState::Fall && self.stepping
    }

    /// How far the body has fallen since the lift-off (m, down +); 0 on the ground.
    pub fn fall_m(&self) -> f32 {
        self.fall_m
    }

    /// Whether the contact estimate is to be held airborne: pushing, with the
    /// wheels still at the edge's corner.
    pub fn at_corner(&self, cfg: &EdgeConfig) -> bool {
        self.state == EdgeState::Push && self.fall_m < cfg.corner_depth_m
    }

    /// Whether the contact estimate is to be held airborne: at the corner
    /// ([`Self::at_corner`]), or braced while the body is in free fall
    /// (see [`EdgeConfig::free_fall_fraction`]): support the hips read then is
    /// the legs' own motion, not ground. Only in Brace: a curb's landing comes
    /// in Push or Fall, gently (the legs' spring), and the filter's 8-16 ms to
    /// see it let the body touch the 0.10 m curb at 0.4 m/s (seeds 0-1).
    pub fn hold_airborne(&self, cfg: &EdgeConfig) -> bool {
        // curbstep (#17): stepping down, the legs' fast reach reads as support too
        self.at_corner(cfg) || ((self.state == EdgeState::Brace || self.stepping_down()) && self.free_fall)
    }

    /// Advances one period of `dt_s`; `push_wanted` decides the push at an
    /// edge lift-off from its speed; the push lasts `push_s` (s, see
    /// [`EdgeConfig::push_reached_rad`]).
    pub fn update(
        &mut self,
        cfg: &EdgeConfig,
        x: &EdgeInput,
        push_wanted: impl Fn(f32) -> bool,
        push_s: f32,
        dt_s: f32,
    ) {
        let still = x.pitch_rate_rad_s.abs() < cfg.settle_pitch_rate_rad_s
            && x.leg_rate_rad_s < cfg.settle_leg_rate_rad_s
            && x.leg_length_rate_m_s < cfg.settle_leg_length_rate_m_s;
        self.still_s = if still && !x.airborne { (self.still_s + dt_s).min(CLOCK_CAP_S) } else { 0.0 };
        self.state_s = (self.state_s + dt_s).min(CLOCK_CAP_S);
        self.update_free_fall(cfg, x, dt_s);
        if !x.airborne && !self.state.in_flight() {
            let k = (dt_s / (cfg.push_speed_filter_s + dt_s)).clamp(0.0, 1.0);
            let v = self.ground_speed_m_s + k * (x.speed_m_s - self.ground_speed_m_s);
            if v.is_finite() {
                self.ground_speed_m_s = v;
            }
        }
        let may_tip = self.state == EdgeState::Ground && x.active && !x.jumping && !x.airborne && !x.lowering;
        let seen = self.slow_roll_off(x)
            && self.ground_speed_m_s >= cfg.tip_min_speed_m_s
            && x.support_fraction < cfg.tip_support_fraction
            && wheels_falling_together(cfg, x.wheel_accel_up_m_s2)
            && x.leg_length_spread_m < cfg.tip_leg_spread_m; // stragglers (#17)
        self.tip_seen_s = if may_tip && seen { (self.tip_seen_s + dt_s).min(CLOCK_CAP_S) } else { 0.0 };
        let confirmed = self.tip_seen_s >= cfg.tip_confirm_s;
        let held = self.tipping && self.tip_s < cfg.tip_hold_s;
        self.tipping = may_tip && ((confirmed && !self.tipping) || held);
        self.tip_s = if self.tipping { (self.tip_s + dt_s).min(CLOCK_CAP_S) } else { 0.0 };
        let event = self.event(cfg, x, push_wanted, push_s);
        if let Some(e) = event {
            let next = self.state.on(e);
            self.pushed = match e {
                EdgeEvent::LiftOffSlow if self.state == EdgeState::Ground => true,
                EdgeEvent::Settled | EdgeEvent::Abort | EdgeEvent::Jumping | EdgeEvent::FalseLiftOff => false,
                _ => self.pushed,
            };
            self.stepping = match e {
                EdgeEvent::LiftOff if self.state == EdgeState::Ground => self.slow_roll_off(x),
                EdgeEvent::Settled | EdgeEvent::Abort | EdgeEvent::Jumping | EdgeEvent::LiftOffSlow => false,
                _ => self.stepping,
            };
            if next != self.state {
                if !self.state.in_flight() && next.in_flight() {
                    self.flight_s = 0.0;
                    self.fall_v_m_s = 0.0;
                    self.fall_m = 0.0;
                    self.liftoff_speed_m_s = self.ground_speed_m_s;
                }
                self.state = next;
                self.state_s = 0.0;
            }
        }
        if self.state.in_flight() {
            self.flight_s = (self.flight_s + dt_s).min(CLOCK_CAP_S);
            // Semi-implicit Euler; a non-finite sample leaves the estimate as it was.
            let v = self.fall_v_m_s + x.accel_up_m_s2 * dt_s;
            if v.is_finite() {
                self.fall_v_m_s = v.clamp(-FALL_SPEED_CAP_M_S, FALL_SPEED_CAP_M_S);
                self.fall_m = (self.fall_m - self.fall_v_m_s * dt_s).clamp(-FALL_SPEED_CAP_M_S, FALL_SPEED_CAP_M_S);
            }
        } else {
            self.flight_s = 0.0;
            self.fall_v_m_s = 0.0;
            self.fall_m = 0.0;
        }
    }

    /// Whether a steep pitch now is part of an edge's flight rather than a fall
    /// (see [`EdgeConfig::tip_grace_s`]).
    pub fn tip_grace(&self, cfg: &EdgeConfig) -> bool {
        self.state.in_flight() && self.flight_s < cfg.tip_grace_s
    }

    /// Low-passes the body's specific force; a non-finite sample leaves it as it was.
    fn update_free_fall(&mut self, cfg: &EdgeConfig, x: &EdgeInput, dt_s: f32) {
        let k = (dt_s / (cfg.free_fall_filter_s + dt_s)).clamp(0.0, 1.0);
        let a = self.support_accel_m_s2 + k * (x.accel_up_m_s2 + x.gravity_m_s2 - self.support_accel_m_s2);
        if a.is_finite() {
            self.support_accel_m_s2 = a.clamp(-FALL_SPEED_CAP_M_S, FALL_SPEED_CAP_M_S);
        }
        self.free_fall = self.support_accel_m_s2 < cfg.free_fall_fraction * x.gravity_m_s2;
        self.free_fall_s = if self.free_fall { (self.free_fall_s + dt_s).min(CLOCK_CAP_S) } else { 0.0 };
    }

    fn event(
        &self,
        cfg: &EdgeConfig,
        x: &EdgeInput,
        push_wanted: impl Fn(f32) -> bool,
        push_s: f32,
    ) -> Option<EdgeEvent> {
        use EdgeState as S;
        if x.jumping {
            return Some(EdgeEvent::Jumping);
        }
        if !x.active {
            return Some(EdgeEvent::Abort);
        }
        let t = self.state_s;
        // Time since lift-off at the end of this period (the push's schedule runs on it).
        let flight_s = self.flight_s + x.dt_s;
        match self.state {
            // curbstep (#17): a slow roll-off steps down, whatever the speed reads as the wheels tip
            S::Ground if x.airborne && self.slow_roll_off(x) => Some(EdgeEvent::LiftOff),
            S::Ground | S::Landed if x.airborne => {
                Some(if push_wanted(x.speed_m_s) { EdgeEvent::LiftOffSlow } else { EdgeEvent::LiftOff })
            }
            // the free fall counted since the touchdown, not the flight's before it
            S::Landed
                if self.pushed && self.free_fall_s.min(t) >= cfg.relift_free_fall_s && t < cfg.relift_window_s =>
            {
                Some(EdgeEvent::StillFalling)
            }
            S::Landed if self.still_s >= cfg.settle_s => Some(EdgeEvent::Settled),
            S::Push | S::Tuck | S::Brace | S::Fall if !x.airborne => Some(EdgeEvent::TouchedDown),
            // pushguard: the body rising at the corner stands on the ground: the lift-off was false
            S::Push if self.at_corner(cfg) && self.fall_m <= -cfg.push_guard_rise_m => Some(EdgeEvent::FalseLiftOff),
            S::Push if (x.push_pose_err_rad < cfg.push_reached_rad && flight_s > push_s) || t >= cfg.push_max_s => {
                Some(EdgeEvent::Pushed)
            }
            S::Tuck if x.tuck_pose_err_rad < cfg.tuck_reached_rad || t >= cfg.tuck_max_s => Some(EdgeEvent::Tucked),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::float_cmp, clippy::unwrap_used)] // tuned angles are copies, not computations; fixed valid poses
    use super::EdgeEvent::*;
    use super::EdgeState::*;
    use super::*;

    #[test]
    fn the_reference_robot_gets_its_tuned_push_and_tuck_back_to_the_bit() {
        let (push, tuck) = edge_hip_poses(&pose::TUNED_FIVE_BAR, pose::TUNED_L0_MIN_M, pose::TUNED_L0_MAX_M);
        assert_eq!((push, tuck), (pose::TUNED_PUSH_PHI_RAD, pose::TUNED_TUCK_PHI_RAD));
        // the recorded poses are what the tuned angles give
        for (phi, frac, phi0) in [
            (pose::TUNED_PUSH_PHI_RAD, pose::PUSH_L0_FRACTION, pose::PUSH_PHI0_RAD),
            (pose::TUNED_TUCK_PHI_RAD, pose::TUCK_L0_FRACTION, pose::TUCK_PHI0_RAD),
        ] {
            let p = pose::TUNED_FIVE_BAR.forward(phi[0], phi[1]).unwrap();
            let l0 = pose::TUNED_L0_MIN_M + frac * (pose::TUNED_L0_MAX_M - pose::TUNED_L0_MIN_M);
            assert!((p.l0_m - l0).abs() < 1e-5 && (p.phi0_rad - phi0).abs() < 1e-5, "{p:?}");
        }
    }

    #[test]
    fn another_robot_gets_the_same_leg_poses_in_its_own_range() {
        let fb = FiveBar::new(0.12, 0.20, 0.20, 0.12, 0.10).unwrap();
        let (lo, hi) = (0.13, 0.30);
        let (push, tuck) = edge_hip_poses(&fb, lo, hi);
        assert_ne!(push, pose::TUNED_PUSH_PHI_RAD);
        for (phi, frac, phi0) in
            [(push, pose::PUSH_L0_FRACTION, pose::PUSH_PHI0_RAD), (tuck, pose::TUCK_L0_FRACTION, pose::TUCK_PHI0_RAD)]
        {
            let p = fb.forward(phi[0], phi[1]).unwrap();
            assert!((p.l0_m - (lo + frac * (hi - lo))).abs() < 2e-4, "L0 {} at {frac}", p.l0_m);
            assert!((p.phi0_rad - phi0).abs() < 2e-3, "phi0 {}", p.phi0_rad);
        }
        // a leg range the legs cannot reach keeps the tuned angles
        assert_eq!(edge_hip_poses(&fb, 5.0, 6.0), (pose::TUNED_PUSH_PHI_RAD, pose::TUNED_TUCK_PHI_RAD));
    }

    #[test]
    fn the_reference_robot_keeps_its_tuned_push_timing_window_and_gains_to_the_bit() {
        let s = EdgeScale::of(&crate::gains::ROBOT);
        assert_eq!(s, EdgeScale { time: 1.0, speed: 1.0, stiffness: 1.0, damping: 1.0, wheel_speed: 1.0 });
        let jc = crate::controller::ControllerConfig::default().jump;
        assert_eq!(
            [jc.push_s, jc.tuck_ramp_s, jc.air_pitch_start_s, jc.push_min_ground_s],
            [0.15, 0.03, 0.2, 0.3],
            "phase times (s)"
        );
        assert_eq!([jc.push_min_speed_m_s, jc.push_max_speed_m_s], [0.45, 0.74]);
        assert_eq!([jc.push_kp, jc.push_kd, jc.air_pitch_kp_nm_rad, jc.air_pitch_kd_nm_s_rad], [40.0, 0.5, 3.0, 0.6]);
        assert_eq!(jc.air_wheel_max_rad_s, 45.0);
        assert_eq!(crate::controller::ControllerConfig::default().edge, EdgeConfig::DEFAULT);
    }

    #[test]
    fn a_smaller_robot_pushes_sooner_slower_and_softer() {
        // every length and mass 0.75x (tests/robot_variants.py's smaller robot)
        let r = crate::gains::ROBOT;
        let small = RobotParams {
            standing_l0_m: 0.75 * r.standing_l0_m,
            wheel_radius_m: 0.75 * r.wheel_radius_m,
            total_mass_kg: 0.75 * r.total_mass_kg,
            ..r
        };
        let s = EdgeScale::of(&small);
        let close = |a: f32, b: f32| (a - b).abs() < 1e-5 * b.abs();
        let t = sqrt(0.75); // the fall through 0.75x the hip height
        assert!(close(s.time, t) && close(s.speed, 0.75 / t), "{s:?}");
        assert!(close(s.stiffness, 0.75 * 0.75) && close(s.damping, 0.75 * 0.75 * t), "{s:?}");
        let c = crate::controller::ControllerConfig::for_robot(small, crate::gains::GAINS);
        assert!(close(c.jump.push_s, 0.15 * t) && close(c.jump.push_max_speed_m_s, 0.74 * 0.75 / t));
        assert!(close(c.jump.air_pitch_kp_nm_rad, 3.0 * 0.5625) && close(c.jump.push_kd, 0.5 * 0.5625 * t));
        assert!(close(c.edge.push_max_s, 0.25 * t) && close(c.edge.corner_depth_m, 0.02 * 0.75));
        assert!(close(c.edge.push_clear_speed_m_s, 0.8 * 0.75 / t) && close(c.edge.push_speed_filter_s, 0.1 * t));
        // the reference robot's 0.5 m/s roll-off is still inside the smaller robot's window
        assert!(c.jump.push_min_speed_m_s < 0.5 && 0.5 < c.jump.push_max_speed_m_s);
        // bad constants change nothing
        let bad = RobotParams { total_mass_kg: f32::NAN, standing_l0_m: -1.0, wheel_radius_m: 0.0, ..r };
        assert_eq!(EdgeScale::of(&bad).stiffness, 1.0);
    }

    #[test]
    fn a_push_and_a_bounce() {
        let path = [LiftOffSlow, Pushed, Tucked, TouchedDown, LiftOffSlow, TouchedDown, Settled];
        let mut s = Ground;
        let states = path.map(|e| {
            s = s.on(e);
            s
        });
        assert_eq!(states, [Push, Tuck, Brace, Landed, Fall, Landed, Ground]);
        assert_eq!(Ground.on(LiftOff), Fall, "fast: no push");
    }

    #[test]
    fn events_out_of_order_change_nothing() {
        assert_eq!(Push.on(TouchedDown), Landed, "a curb's landing ends the push");
        assert_eq!(Ground.on(TouchedDown), Ground);
        assert_eq!(Push.on(FalseLiftOff), Landed);
        assert_eq!(Fall.on(FalseLiftOff), Fall);
        assert_eq!(Ground.on(Settled), Ground);
        assert_eq!(Fall.on(Tucked), Fall);
        assert_eq!(Brace.on(LiftOffSlow), Brace);
        for (i, s) in EdgeState::ALL.iter().enumerate() {
            assert_eq!(s.code() as usize, i, "{}", s.name());
            assert_eq!(s.on(Abort), Ground);
            assert_eq!(s.on(Jumping), Landed);
        }
    }

    const PUSH_S: f32 = 0.15;

    fn input() -> EdgeInput {
        EdgeInput {
            active: true,
            jumping: false,
            airborne: false,
            speed_m_s: 0.5,
            push_pose_err_rad: 1.0,
            tuck_pose_err_rad: 1.0,
            accel_up_m_s2: 0.0,
            gravity_m_s2: crate::gains::ROBOT.gravity_m_s2,
            pitch_rate_rad_s: 0.0,
            leg_rate_rad_s: 0.0,
            leg_length_rate_m_s: 0.0,
            step_down_below_m_s: 0.0,
            support_fraction: 1.0,
            wheel_accel_up_m_s2: [0.0; 2],
            lowering: false,
            leg_length_spread_m: 0.0,
            dt_s: 0.002,
        }
    }

    #[test]
    fn a_slow_roll_off_steps_down_whatever_the_speed_reads_at_the_corner() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let g = crate::gains::ROBOT.gravity_m_s2;
        let push_window = |v: f32| (0.45..0.74).contains(&v);
        // rolling settled at `ground_m_s`, then off the edge reading 0.5 m/s (inside the push's window)
        let roll_off = |ground_m_s: f32| {
            let mut m = EdgeMachine::default();
            let rolling = EdgeInput { speed_m_s: ground_m_s, step_down_below_m_s: 0.45, ..input() };
            for _ in 0..500 {
                m.update(&cfg, &rolling, push_window, PUSH_S, dt);
            }
            let off = EdgeInput { airborne: true, accel_up_m_s2: -g, speed_m_s: 0.5, ..rolling };
            m.update(&cfg, &off, push_window, PUSH_S, dt);
            (m, off)
        };
        let (mut m, off) = roll_off(0.3);
        assert_eq!(m.state(), Fall, "0.3 m/s: below the push's window, no push");
        assert!(m.reaching_down());
        assert!(m.stepping_down());
        // falling freely, the legs' fast reach is no touchdown
        for _ in 0..10 {
            m.update(&cfg, &off, push_window, PUSH_S, dt);
        }
        assert!(m.hold_airborne(&cfg));
        // the touchdown's impact ends it; landed, nothing is stepping down
        let impact = EdgeInput { airborne: false, accel_up_m_s2: 10.0 * g, ..off };
        m.update(&cfg, &impact, push_window, PUSH_S, dt);
        m.update(&cfg, &impact, push_window, PUSH_S, dt);
        assert_eq!(m.state(), Landed);
        assert!(!m.stepping_down() && !m.hold_airborne(&cfg));
        // rolling off in the window: the push, no step down
        let (m, _) = roll_off(0.5);
        assert_eq!(m.state(), Push);
        assert!(!m.stepping_down());
        // rolling backward off something: no step down (the legs' reach is for a forward roll-off)
        let (m, _) = roll_off(-0.3);
        assert!(!m.stepping_down());
    }

    #[test]
    fn wheels_losing_their_support_at_a_slow_roll_reach_down_before_the_lift_off() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let rolling = |v: f32| EdgeInput { speed_m_s: v, step_down_below_m_s: 0.45, ..input() };
        let settle = |v: f32| {
            let mut m = EdgeMachine::default();
            for _ in 0..500 {
                m.update(&cfg, &rolling(v), |_| false, PUSH_S, dt);
            }
            m
        };
        let falling = [2.0 * cfg.tip_wheel_accel_m_s2; 2];
        let unloading = |v: f32, f: f32| EdgeInput { support_fraction: f, wheel_accel_up_m_s2: falling, ..rolling(v) };
        let mut m = settle(0.2);
        assert!(!m.reaching_down(), "standing on its wheels");
        m.update(&cfg, &unloading(0.2, cfg.tip_support_fraction + 0.05), |_| false, PUSH_S, dt);
        assert!(!m.reaching_down(), "a small unloading");
        m.update(&cfg, &unloading(0.2, cfg.tip_support_fraction - 0.05), |_| false, PUSH_S, dt);
        assert!(!m.reaching_down(), "a single period of it: a bump's jolt");
        for _ in 0..((cfg.tip_confirm_s / dt) as usize + 1) {
            m.update(&cfg, &unloading(0.2, cfg.tip_support_fraction - 0.05), |_| false, PUSH_S, dt);
        }
        assert!(m.reaching_down() && m.state() == Ground, "tipping over the corner, still on it");
        // held for tip_hold_s though the reach loads the wheels again, then over
        let loaded = rolling(0.2);
        m.update(&cfg, &loaded, |_| false, PUSH_S, dt);
        assert!(m.reaching_down(), "held");
        for _ in 0..((cfg.tip_hold_s / dt) as usize + 1) {
            m.update(&cfg, &loaded, |_| false, PUSH_S, dt);
        }
        assert!(!m.reaching_down(), "loaded again past tip_hold_s");
        // one wheel dropping off a bump, the other not: no edge; nor while sitting down
        let bump = [falling[0] - 2.0 * cfg.tip_wheel_accel_spread_m_s2, falling[1]];
        m.update(&cfg, &EdgeInput { wheel_accel_up_m_s2: bump, ..unloading(0.2, 0.5) }, |_| false, PUSH_S, dt);
        assert!(!m.reaching_down(), "a bump under one wheel");
        let uneven = EdgeInput { leg_length_spread_m: 2.0 * cfg.tip_leg_spread_m, ..unloading(0.2, 0.5) };
        for _ in 0..((cfg.tip_confirm_s / dt) as usize + 2) {
            m.update(&cfg, &uneven, |_| false, PUSH_S, dt);
        }
        assert!(!m.reaching_down(), "a bump under one wheel: the legs at different lengths");
        m.update(&cfg, &EdgeInput { wheel_accel_up_m_s2: [0.0; 2], ..unloading(0.2, 0.5) }, |_| false, PUSH_S, dt);
        assert!(!m.reaching_down(), "unloaded, the wheels not falling");
        m.update(&cfg, &EdgeInput { lowering: true, ..unloading(0.2, 0.5) }, |_| false, PUSH_S, dt);
        assert!(!m.reaching_down(), "sitting down");
        // not at the push's speeds (the push is for those), not disabled (step_down_below 0), not in a jump
        let mut creeping = settle(0.5 * cfg.tip_min_speed_m_s);
        creeping.update(&cfg, &unloading(0.5 * cfg.tip_min_speed_m_s, 0.1), |_| false, PUSH_S, dt);
        assert!(!creeping.reaching_down(), "standing or creeping: no edge");
        let mut fast = settle(0.6);
        fast.update(&cfg, &unloading(0.6, 0.1), |_| false, PUSH_S, dt);
        assert!(!fast.reaching_down());
        let mut off = settle(0.2);
        off.update(&cfg, &EdgeInput { step_down_below_m_s: 0.0, ..unloading(0.2, 0.1) }, |_| false, PUSH_S, dt);
        assert!(!off.reaching_down());
        let mut jumping = settle(0.2);
        jumping.update(&cfg, &EdgeInput { jumping: true, ..unloading(0.2, 0.1) }, |_| false, PUSH_S, dt);
        assert!(!jumping.reaching_down());
    }

    #[test]
    fn measured_state_moves_the_machine_not_the_clock() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let yes = |_: f32| true;
        let mut m = EdgeMachine::default();
        let g = crate::gains::ROBOT.gravity_m_s2;
        let air = EdgeInput { airborne: true, accel_up_m_s2: -g, ..input() };
        m.update(&cfg, &air, yes, PUSH_S, dt);
        assert_eq!(m.state(), Push);
        assert!(m.at_corner(&cfg));
        // Falling, the hips not yet at the push pose: pushing, past push_s.
        let n_fall = PUSH_S / dt;
        for _ in 0..(n_fall as usize + 5) {
            m.update(&cfg, &air, yes, PUSH_S, dt);
        }
        assert_eq!(m.state(), Push);
        assert!(!m.at_corner(&cfg), "fallen {} m: past the corner", m.fall_m());
        assert!((m.fall_m() - 0.5 * g * (m.flight_s() * m.flight_s())).abs() < 0.01, "{}", m.fall_m());
        // At the push pose: tuck, then brace once the hips are at the tuck pose.
        let pressing = EdgeInput { push_pose_err_rad: 0.0, ..air };
        m.update(&cfg, &pressing, yes, PUSH_S, dt);
        assert_eq!(m.state(), Tuck);
        m.update(&cfg, &EdgeInput { tuck_pose_err_rad: 0.0, ..air }, yes, PUSH_S, dt);
        assert_eq!(m.state(), Brace);
        assert!((m.flight_s() - (n_fall as usize + 8) as f32 * dt).abs() < 1e-4, "{}", m.flight_s());
        // Touchdown; a rebound before the robot is still is a bounce.
        m.update(&cfg, &input(), yes, PUSH_S, dt);
        assert_eq!(m.state(), Landed);
        assert!(m.flight_s() == 0.0);
        m.update(&cfg, &air, yes, PUSH_S, dt);
        assert_eq!(m.state(), Fall);
        m.update(&cfg, &input(), yes, PUSH_S, dt);
        // Rocking keeps it Landed however long it lasts ...
        let rocking = EdgeInput { pitch_rate_rad_s: 2.0 * cfg.settle_pitch_rate_rad_s, ..input() };
        for _ in 0..1000 {
            m.update(&cfg, &rocking, yes, PUSH_S, dt);
        }
        assert_eq!(m.state(), Landed);
        // ... still for settle_s makes the next lift-off an edge again.
        for _ in 0..=((cfg.settle_s / dt) as usize) {
            m.update(&cfg, &input(), yes, PUSH_S, dt);
        }
        assert_eq!(m.state(), Ground);
        m.update(&cfg, &air, |_| false, PUSH_S, dt);
        assert_eq!(m.state(), Fall, "too fast for the push");
    }

    #[test]
    fn ground_below_the_corner_ends_the_push_a_curb() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let g = crate::gains::ROBOT.gravity_m_s2;
        let mut m = EdgeMachine::default();
        let air = EdgeInput { airborne: true, accel_up_m_s2: -g, ..input() };
        while m.fall_m() < cfg.corner_depth_m {
            m.update(&cfg, &air, |_| true, PUSH_S, dt);
            assert_eq!(m.state(), Push);
        }
        assert!(!m.at_corner(&cfg));
        m.update(&cfg, &input(), |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Landed);
    }

    #[test]
    fn braced_support_read_in_free_fall_is_no_touchdown() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let g = crate::gains::ROBOT.gravity_m_s2;
        let mut m = EdgeMachine::default();
        let air =
            EdgeInput { airborne: true, accel_up_m_s2: -g, push_pose_err_rad: 0.0, tuck_pose_err_rad: 0.0, ..input() };
        while m.state() != Brace {
            m.update(&cfg, &air, |_| true, PUSH_S, dt);
            // pushing past the corner nothing is held: a curb's landing comes there
            if m.state() == Push && !m.at_corner(&cfg) {
                assert!(!m.hold_airborne(&cfg));
            }
        }
        assert!(m.hold_airborne(&cfg), "braced, falling freely: the hips' support reading is held off");
        // a leg swing's jolt (2.5 g for a period) does not end the free fall ...
        m.update(&cfg, &EdgeInput { accel_up_m_s2: 1.5 * g, ..air }, |_| true, PUSH_S, dt);
        assert!(m.hold_airborne(&cfg));
        // ... a touchdown's impact (10 g) does, within a period, and the landing is seen
        let impact = EdgeInput { airborne: false, accel_up_m_s2: 10.0 * g, ..air };
        m.update(&cfg, &EdgeInput { airborne: true, ..impact }, |_| true, PUSH_S, dt);
        assert!(!m.hold_airborne(&cfg));
        m.update(&cfg, &impact, |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Landed);
        assert!(!m.hold_airborne(&cfg), "on the ground nothing is held");
    }

    #[test]
    fn a_touchdown_after_a_push_that_keeps_falling_is_back_in_the_air() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let g = crate::gains::ROBOT.gravity_m_s2;
        let air = EdgeInput { airborne: true, accel_up_m_s2: -g, ..input() };
        // the legs' swing read as support: "grounded", the body still in free fall
        let false_ground = EdgeInput { airborne: false, ..air };
        let n_relift = (cfg.relift_free_fall_s / dt) as usize;
        let mut m = EdgeMachine::default();
        m.update(&cfg, &air, |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Push);
        m.update(&cfg, &false_ground, |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Landed);
        // Landed until the body has been in free fall for relift_free_fall_s, then braced
        let mut periods = 0;
        while m.state() == Landed && periods < 10 * n_relift {
            assert!(m.free_fall_s < cfg.relift_free_fall_s);
            m.update(&cfg, &false_ground, |_| true, PUSH_S, dt);
            periods += 1;
        }
        assert_eq!(m.state(), Brace, "{} s in free fall on the ground: in the air", m.free_fall_s);
        assert!(periods >= n_relift - 1 && periods <= n_relift + 6, "{periods} periods");
        assert!(m.hold_airborne(&cfg), "braced in free fall, the support reading is held off");
        // the real touchdown: the body held up, several g
        m.update(&cfg, &EdgeInput { accel_up_m_s2: 5.0 * g, ..false_ground }, |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Landed);
        // a landing that holds the body up stays a landing however long
        let standing = EdgeInput { accel_up_m_s2: 0.0, pitch_rate_rad_s: 1.0, ..input() };
        for _ in 0..(4 * n_relift) {
            m.update(&cfg, &standing, |_| true, PUSH_S, dt);
        }
        assert_eq!(m.state(), Landed);
        // past relift_window_s of the landing a free fall is the landing's bounce, not a false touchdown
        for _ in 0..(2 * n_relift) {
            m.update(&cfg, &false_ground, |_| true, PUSH_S, dt);
        }
        assert_eq!(m.state(), Landed);
        // settled: the push is over, and a later unpushed flight's free fall on the "ground" is
        // the contact estimate's to judge (no push, no brace)
        for _ in 0..=((cfg.settle_s / dt) as usize) {
            m.update(&cfg, &input(), |_| true, PUSH_S, dt);
        }
        assert_eq!(m.state(), Ground);
        m.update(&cfg, &air, |_| false, PUSH_S, dt);
        assert_eq!(m.state(), Fall);
        for _ in 0..(2 * n_relift) {
            m.update(&cfg, &false_ground, |_| false, PUSH_S, dt);
        }
        assert_eq!(m.state(), Landed);
    }

    #[test]
    fn a_steep_pitch_in_a_flight_is_no_fall_until_the_grace_ends() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let mut m = EdgeMachine::default();
        assert!(!m.tip_grace(&cfg), "on the ground the tip detector counts");
        let air = EdgeInput { airborne: true, ..input() };
        m.update(&cfg, &air, |_| false, PUSH_S, dt);
        assert!(m.tip_grace(&cfg));
        for _ in 0..((cfg.tip_grace_s / dt) as usize + 1) {
            m.update(&cfg, &air, |_| false, PUSH_S, dt);
        }
        assert!(!m.tip_grace(&cfg), "a flight that never ends (lying, wheels up) is a fall again");
    }

    #[test]
    fn the_push_softens_toward_the_speed_that_clears_the_edge_unaided() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let strength_at = |v: f32, last_v: f32| {
            let mut m = EdgeMachine::default();
            let ground = EdgeInput { speed_m_s: v, ..input() };
            for _ in 0..((5.0 * cfg.push_speed_filter_s / dt) as usize) {
                m.update(&cfg, &ground, |_| true, PUSH_S, dt);
            }
            // the wheels tipping over the corner: the estimate jumps in the last period
            m.update(&cfg, &EdgeInput { speed_m_s: last_v, ..ground }, |_| true, PUSH_S, dt);
            m.update(&cfg, &EdgeInput { airborne: true, speed_m_s: last_v, ..ground }, |_| true, PUSH_S, dt);
            assert_eq!(m.state(), Push);
            m.push_strength(&cfg)
        };
        assert_eq!(strength_at(0.45, 0.45), 1.0, "slow: the full push");
        assert_eq!(strength_at(0.5, 0.55), 1.0);
        let (mid, fast) = (strength_at(0.65, 0.65), strength_at(0.7, 0.7));
        assert!((mid - 0.5).abs() < 0.02 && (fast - 1.0 / 3.0).abs() < 0.02, "{mid} {fast}");
        // the lift-off's jump in the estimate (0.65 read as 0.71) is not the roll-off speed
        assert!((strength_at(0.65, 0.71) - mid).abs() < 0.05);
        assert_eq!(strength_at(0.9, 0.9), cfg.push_min_strength);
        let none = EdgeConfig { push_clear_speed_m_s: cfg.push_full_speed_m_s, ..cfg };
        assert_eq!(EdgeMachine::default().push_strength(&none), 1.0, "no span: the full push");
    }

    #[test]
    fn the_safety_bounds_end_a_push_and_a_tuck_that_never_arrive() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let mut m = EdgeMachine::default();
        let air = EdgeInput { airborne: true, push_pose_err_rad: 0.0, ..input() };
        m.update(&cfg, &air, |_| true, PUSH_S, dt);
        let n = (cfg.push_max_s / dt) as usize + 2;
        for _ in 0..n {
            m.update(&cfg, &air, |_| true, PUSH_S, dt);
        }
        assert_eq!(m.state(), Tuck);
        for _ in 0..((cfg.tuck_max_s / dt) as usize + 2) {
            m.update(&cfg, &air, |_| true, PUSH_S, dt);
        }
        assert_eq!(m.state(), Brace);
        // Not balancing any more: back to Ground, whatever the phase.
        m.update(&cfg, &EdgeInput { active: false, ..air }, |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Ground);
    }

    #[test]
    fn a_push_that_lifts_the_body_stands_on_the_ground_the_lift_off_was_false() {
        let cfg = EdgeConfig::DEFAULT;
        let dt = 0.002;
        let g = crate::gains::ROBOT.gravity_m_s2;
        // a bump read as a lift-off: the push's legs, swinging back on the floor, lift the body
        let lifted = EdgeInput { airborne: true, accel_up_m_s2: 0.5 * g, ..input() };
        let mut m = EdgeMachine::default();
        m.update(&cfg, &lifted, |_| true, PUSH_S, dt);
        assert_eq!(m.state(), Push);
        let mut periods = 1;
        while m.state() == Push && periods < 200 {
            m.update(&cfg, &lifted, |_| true, PUSH_S, dt);
            periods += 1;
        }
        assert_eq!(m.state(), Landed, "the wheels never left the ground: no push");
        // fall_m = -a t^2 / 2 reaches -push_guard_rise_m at t = sqrt(2 r / a)
        let t = sqrt(2.0 * cfg.push_guard_rise_m / (0.5 * g));
        assert!((periods as f32 * dt - t).abs() <= 2.0 * dt, "{periods} periods against {t} s");
        assert!(!m.hold_airborne(&cfg));
        // no push was made: the landing's free fall is not a push's false touchdown (no Brace)
        let still_airborne = EdgeInput { accel_up_m_s2: -g, ..input() };
        for _ in 0..((cfg.relift_window_s / dt) as usize) {
            m.update(&cfg, &still_airborne, |_| true, PUSH_S, dt);
            assert_eq!(m.state(), Landed);
        }
        // off a real edge's corner the body falls: the push goes on, past the corner too
        let mut m = EdgeMachine::default();
        let fall = EdgeInput { airborne: true, accel_up_m_s2: -g, ..input() };
        for _ in 0..50 {
            m.update(&cfg, &fall, |_| true, PUSH_S, dt);
        }
        assert_eq!(m.state(), Push);
        // a body the kick throws up by half of push_guard_rise_m (then falling) pushes on
        let kick = EdgeInput { accel_up_m_s2: g, ..fall };
        let mut m = EdgeMachine::default();
        let n_kick = (sqrt(0.5 * cfg.push_guard_rise_m / g) / dt) as usize; // r/4 in the kick, r/4 after
        for _ in 0..n_kick {
            m.update(&cfg, &kick, |_| true, PUSH_S, dt);
        }
        for _ in 0..100 {
            m.update(&cfg, &fall, |_| true, PUSH_S, dt);
            assert_eq!(m.state(), Push, "fallen {} m", m.fall_m());
        }
        assert!(m.fall_m() > 0.0 && !m.at_corner(&cfg));
    }
}
