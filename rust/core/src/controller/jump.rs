//! The jump as an explicit state machine: crouch → thrust → retract in
//! flight → land → recover → cooldown.
//!
//! A robot whose centre of mass is not over its hips (a payload, a CoM
//! offset) balances with its legs leaning (wheels under the centre of mass,
//! |θ| up to ~0.3 rad at the crouch). The thrust therefore pushes the ground
//! vertically, through the centre of mass, not along the leaning leg (which
//! threw such robots forward at 0.2 m/s spinning at 300-460 deg/s, 13-20 deg
//! at touchdown); the flight holds the legs at the angle they will balance at
//! when they land ([`Takeoff`]).

use crate::fivebar::Jacobian;
use crate::math::{asin, cos, sin};

/// Phase of a jump.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JumpState {
    /// No jump under way; a request starts one.
    Idle,
    /// Shortening the legs to store stroke for the thrust.
    Crouch,
    /// Full leg force until the legs are nearly straight.
    Thrust,
    /// In flight: legs pulled up for clearance.
    Retract,
    /// Legs out to the landing length, waiting for touchdown.
    Land,
    /// On the ground again: cushioning, balance at the landing length.
    Recover,
    /// Balancing normally; requests are ignored until it ends.
    Cooldown,
}

/// What moves the jump machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JumpEvent {
    /// The operator asked for a jump (rising edge), while balancing on the ground.
    Requested,
    /// The legs reached the crouch length (or the crouch timed out).
    Crouched,
    /// The legs reached the end of the thrust stroke (or the thrust timed out).
    Extended,
    /// The legs are up (or the retract time is over).
    Retracted,
    /// A wheel is on the ground again.
    TouchedDown,
    /// The current timed phase is over.
    Elapsed,
    /// Balance was lost or the robot was disabled: abandon the jump.
    Abort,
}

impl JumpState {
    /// All states, in telemetry-code order.
    pub const ALL: [JumpState; 7] = [
        JumpState::Idle,
        JumpState::Crouch,
        JumpState::Thrust,
        JumpState::Retract,
        JumpState::Land,
        JumpState::Recover,
        JumpState::Cooldown,
    ];

    /// Stable name, for logs and Python.
    pub const fn name(self) -> &'static str {
        match self {
            JumpState::Idle => "Idle",
            JumpState::Crouch => "Crouch",
            JumpState::Thrust => "Thrust",
            JumpState::Retract => "Retract",
            JumpState::Land => "Land",
            JumpState::Recover => "Recover",
            JumpState::Cooldown => "Cooldown",
        }
    }

    /// Numeric code for telemetry (index in [`JumpState::ALL`]).
    pub const fn code(self) -> u8 {
        match self {
            JumpState::Idle => 0,
            JumpState::Crouch => 1,
            JumpState::Thrust => 2,
            JumpState::Retract => 3,
            JumpState::Land => 4,
            JumpState::Recover => 5,
            JumpState::Cooldown => 6,
        }
    }

    /// The state after `event`; events that do not apply change nothing.
    pub const fn on(self, event: JumpEvent) -> JumpState {
        use JumpEvent as E;
        use JumpState as S;
        match (self, event) {
            (_, E::Abort) => S::Idle,
            (S::Idle, E::Requested) => S::Crouch,
            (S::Crouch, E::Crouched) => S::Thrust,
            (S::Thrust, E::Extended) => S::Retract,
            (S::Retract, E::Retracted) => S::Land,
            (S::Land, E::TouchedDown) => S::Recover,
            (S::Recover, E::Elapsed) => S::Cooldown,
            (S::Cooldown, E::Elapsed) => S::Idle,
            (s, _) => s,
        }
    }

    /// Whether the wheels are (meant to be) off the ground.
    pub const fn in_flight(self) -> bool {
        matches!(self, JumpState::Retract | JumpState::Land)
    }
}

/// Jump tuning (lengths in m, forces in N, times in s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JumpConfig {
    /// Leg length to crouch to (m).
    pub crouch_l0_m: f32,
    /// The thrust starts once both legs are this close to vertical and still (rad).
    pub settle_theta_rad: f32,
    /// Thrust anyway after crouching this long (s).
    pub crouch_timeout_s: f32,
    /// End of the thrust stroke (m).
    pub thrust_end_l0_m: f32,
    /// Upper bound on the thrust force (N); the hip torque limit binds first at most poses.
    pub thrust_force_n: f32,
    /// Give up thrusting after this long (s).
    pub thrust_timeout_s: f32,
    /// Leg length in flight (m).
    pub retract_l0_m: f32,
    /// Time allowed for the retraction (s).
    pub retract_s: f32,
    /// Leg length at touchdown (m).
    pub land_l0_m: f32,
    /// Longest wait for touchdown before recovering anyway (s): a 15 cm
    /// clearance jump is in the air for about 0.45 s.
    pub land_timeout_s: f32,
    /// Cushioning after touchdown (s).
    pub recover_s: f32,
    /// No new jump for this long after recovering (s).
    pub cooldown_s: f32,
    /// Leg angle held while falling off an edge (rad, negative = wheels ahead):
    /// swinging the legs forward pulls the rear knees clear of the edge.
    pub fall_theta_rad: f32,
    /// Leg length held while falling off an edge (m).
    pub fall_l0_m: f32,
    /// Rolling off an edge at least this fast (m/s) the legs push off it (see
    /// `push_s`). Slower, the push does not keep the rear off a platform's edge
    /// anyway (0.2-0.4 m/s: 0 of 3 seeds off 0.3 m with or without it), and it
    /// costs the 0.10 m curb (0.2 / 0.3 m/s: 0/2 seeds land clean with the
    /// push, 3/3 without): the legs long and forward clear a curb's corner.
    pub push_min_speed_m_s: f32,
    /// ... and only after this long on the ground (s): a landing's bounce (the
    /// legs' rebound, 0.1-0.15 s after a 1 m drop's touchdown) is no edge, and
    /// pushing then swung the legs back and whipped the body ~800 deg/s nose-up.
    pub push_min_ground_s: f32,
    /// ... and slower than this (m/s): from 0.75 m/s the rear overhang (bumper
    /// 0.17 m behind the hips) passes the edge before the body has fallen to it
    /// without help. Measured off the 0.5 m platform (seed 0): the push lands
    /// at 0.5-0.6 m/s; at 0.3-0.4 m/s the bumper still strikes the edge; at
    /// 0.65-0.7 m/s it clears the edge but lands too far nose-up and falls
    /// (without the push the bumper strikes the edge there).
    /// edges (#17): 0.74, between the speed estimate at lift-off of a 0.7 m/s
    /// roll-off (0.713-0.721 m/s, seeds 0-2: it overshoots the command) and of
    /// a 0.75 m/s one (0.759-0.768): at 0.72 the 0.7 m/s roll-offs got the push
    /// on some seeds and not on others (0.3 / 0.5 m: 1/6, 2/6 → 3/3, 3/3 at
    /// seeds 0-2 with the push on every seed). Scaled with the robot (`edge::EdgeScale`).
    pub push_max_speed_m_s: f32,
    /// How long after an edge lift-off the legs are swung back (s): the wheels,
    /// just past the edge, press on its corner, which throws the robot forward
    /// (and nose-up): at 0.5 m/s the hips are 0.78 m out instead of 0.73 m when
    /// the body reaches the edge's height, and the rear bumper clears it.
    pub push_s: f32,
    /// Hip angles (φ1, φ4) of the push (rad): rear thigh back at its stop, front
    /// thigh down (legs 0.48 rad behind the body's vertical, L0 0.21 m).
    pub push_phi_rad: [f32; 2],
    /// Hip angles (φ1, φ4) after the push (rad): legs swung forward (0.31 rad,
    /// L0 0.24 m), which turns the body, pitched nose-up by the push, back
    /// toward level for the landing.
    pub tuck_phi_rad: [f32; 2],
    /// Time over which the hip targets walk from the push to the tuck (s).
    pub tuck_ramp_s: f32,
    /// Hip joint stiffness and damping of the push and tuck (N·m/rad, N·m·s/rad).
    pub push_kp: f32,
    /// See `push_kp`.
    pub push_kd: f32,
    /// After an edge push, this long after lift-off (s) the hips leave the tuck's
    /// angle targets for `push_land_theta` and the wheels start to act as reaction
    /// wheels on the body's pitch (see `air_pitch_kd_nm_s_rad`): after the push
    /// and the tuck, whose leg swings shake the pitch rate.
    pub air_pitch_start_s: f32,
    /// Wheel torque per wheel (N·m) per rad of nose-up pitch in such a fall
    /// (the torque spins the wheels backward, which turns the body nose-down).
    pub air_pitch_kp_nm_rad: f32,
    /// ... and per rad/s of nose-up pitch rate. The push leaves the body turning
    /// nose-up at ~95 deg/s at 0.7 m/s (it landed 22-26 deg nose-up and fell
    /// back); at 0.5-0.6 m/s the rear bumper grazing the edge's face takes most
    /// of that spin out, at 0.7 m/s the bumper clears the edge and only this
    /// (and the legs, `push_land_theta_rad`) is left to do it.
    pub air_pitch_kd_nm_s_rad: f32,
    /// From `air_pitch_start_s` until touchdown after an edge push the legs hold
    /// the tuck's angle to the body, but the wheels no further ahead than this
    /// (rad, from the world vertical, negative = ahead; see `push_land_theta`).
    pub push_land_theta_rad: f32,
    /// The tuck's leg angle relative to the body's vertical (rad, negative =
    /// wheels ahead): what `tuck_phi_rad` gives.
    pub tuck_theta_rad: f32,
    /// No reaction torque that would spin a wheel further past this (rad/s,
    /// relative to its leg): near the motor's no-load speed it gives nothing.
    pub air_wheel_max_rad_s: f32,
    /// Stiffness and damping of the leg during retract/land (N/m, N·s/m).
    pub flight_kp: f32,
    /// See `flight_kp`.
    pub flight_kd: f32,
    // ---- jump (#17): thrust through the centre of mass, landing at the balanced lean ----
    /// The thrust makes the ground force vertical for a leg leaning up to this
    /// far (rad, from the world vertical); beyond, it leans with the leg by the
    /// excess. 0.35 rad: the campaign's worst lean at the crouch (0.8 kg on the
    /// plate's edge plus 2 cm of CoM offset: ~3.5 cm over a 0.11 m leg, 0.32 rad),
    /// while tan θ (the hip torque it costs per newton) stays below 0.37.
    pub thrust_max_theta_rad: f32,
    /// The crouch ends once the legs lean no more than this (rad, from the
    /// world vertical) besides being still (`settle_theta_rad`): the lean is
    /// where the robot balances, not an error, as long as the thrust can push
    /// vertically from it (`thrust_max_theta_rad`).
    pub settle_max_lean_rad: f32,
    /// The landing lean is the crouch's horizontal wheel offset over the
    /// landing leg length, at most this fraction of it (dimensionless): asin
    /// stays well inside its domain for any measurement.
    pub land_max_lean_ratio: f32,
    /// A crouch that stalls short of `crouch_l0_m` by less than this (m) is
    /// done once the legs stop shortening (`crouch_stalled_rate_m_s`): a leaning
    /// robot's thigh meets its stop at 0.126 m instead of 0.11 m, and waited
    /// the whole `crouch_timeout_s` (0.8 s of creeping) for a length it cannot reach.
    pub crouch_stall_band_m: f32,
    /// "Stopped shortening" (m/s) for `crouch_stall_band_m`.
    pub crouch_stalled_rate_m_s: f32,
    /// The thrust waits for the speed to be within this of its reference (m/s):
    /// the take-off keeps the ground speed, and a robot still running from a
    /// bad landing (0.45 m/s at 5.5 ms latency) took off into a fall.
    pub settle_speed_m_s: f32,
    // ---- jump (#17, session 6): a still take-off, the legs held in flight, the legs extending together ----
    /// The thrust waits for the body's pitch rate to be below this (rad/s): a
    /// crouch that ends on the thigh's stop leaves the body turning at up to
    /// 40 deg/s, which the flight keeps (campaign robot 5: 14 deg/s through the
    /// air, 7.7 deg nose-down at touchdown).
    pub settle_pitch_rate_rad_s: f32,
    /// The legs' angle to the body (θ + φ) is taken for the flight while the
    /// legs are at least this much (m) short of `thrust_end_l0_m`: nearer the
    /// stroke's end they meet their extension stop, whose jolt (along a leaning
    /// leg, off the body's centre of mass) spins the body against the legs for
    /// a few periods (campaign robot 90: 500 deg/s).
    pub liftoff_margin_m: f32,
    /// How far (0-1) the flight walks the legs' angle to the body from the
    /// lift-off's toward the one that would land the wheels under the centre
    /// of mass (`Takeoff::landing_target_rad`). In the air the body turns by
    /// ~0.8 of every radian the legs swing against it (the legs are ~3.5 times
    /// its inertia): campaign robot 90's walk of −0.16 rad turned its body
    /// ~8 deg nose-down in the air; held (0) (with `settle_pitch_rate_rad_s`)
    /// its landing peak went from 18.6 to 15.7 deg.
    pub flight_walk: f32,
    /// A leg this much (m) longer than the other during the thrust gets none of
    /// the thrust (linearly from none ahead), and `thrust_sync_m_s` of extension
    /// speed ahead the same: the legs push at the hips' limit alike, so the one
    /// the centre of mass loads less (a payload or CoM off to a side) ran ahead,
    /// ran out of stroke first and rolled the robot off sideways (campaign robot
    /// 8: 3.4 deg of roll, 0.28 m/s sideways at take-off, 0.15 m per jump that no
    /// wheel can roll back).
    pub thrust_sync_m: f32,
    /// See `thrust_sync_m` (m/s).
    pub thrust_sync_m_s: f32,
    // ---- landing (#17, session 7): the wheels hold the body's pitch through the flight ----
    /// In a jump's flight the wheels act as reaction wheels on the body's pitch
    /// error from the take-off's (N·m per wheel per rad) ...
    pub flight_pitch_kp_nm_rad: f32,
    /// ... and on its pitch rate (N·m per wheel per rad/s).
    pub flight_pitch_kd_nm_s_rad: f32,
    /// ... once the leg extends no faster than this (m/s): the legs stopping
    /// after the thrust (braked or at their stop) spin the body against them
    /// for ~20 ms (up to 500 deg/s), a swap of spin between body and legs that
    /// the legs' hold to the body undoes; fed to the wheels it spent their
    /// whole speed range in 10 ms.
    pub flight_pitch_max_dl0_m_s: f32,
    /// In a jump's flight the legs' angle to the body (θ + φ) is moved by this
    /// much (rad per rad, dimensionless) against the body's pitch error from
    /// the take-off's: the body turns back ~0.8 rad per radian the legs swing
    /// against it (the legs are ~3.5 times its inertia). landpitch (#17): 5 (was 3): s13 on
    /// 45 default-campaign runs (27 that failed the landing or attitude criterion, 18 others)
    /// landing |pitch| failures 17 -> 12; on 78 runs that passed the landing (samples 21-110)
    /// median 2.5 -> 2.3 deg, 90th pct 5.0 -> 4.4 deg, none over 6 deg either way (before the
    /// Recover hold, `Controller::jump_air_hold`: 3 -> 20 failures, 5 -> 12, 7 -> 17, 10 -> 18).
    pub flight_pitch_leg_gain: f32,
    /// The pitch (rad) the flight holds is this fraction (0-1) of the take-off's:
    /// 0 flies the body level, whatever it balanced at.
    pub flight_pitch_keep: f32,
    // ---- legstop (#17): the legs leave the ground without the roll of their extension ----
    /// From the middle of the thrust stroke on, the leg on the centre of
    /// mass's side (the one the crouch loads more, `Takeoff::load_imbalance`)
    /// pushes with 1 − this × the imbalance of its thrust (dimensionless), and
    /// the other leg with all of it (no `thrust_sync`). The legs leave the
    /// ground extending at the hips' no-load speed alike, and along a line
    /// that misses a centre of mass off to a side that motion carries roll
    /// momentum, which their extension stop hands to the whole robot in the
    /// air (campaign robot 10: +50 deg/s, 20-24 deg of roll at touchdown, made
    /// in the 10 ms of the stop): the nearer leg easing off sets the body
    /// rolling the other way on the ground, which cancels it (robot 10: 2 deg).
    /// 12: the support estimates read an imbalance of 0.04-0.13 on the robots
    /// that rolled, which all wanted most of the near leg's thrust gone (s13
    /// samples 0-31: landing roll 6.8 -> 3.6 deg median per jump, 12.7 -> 7.8
    /// deg 90th pct); 18 rolled them no less (3.4 deg) but delayed the lift-off
    /// detection on 3 more robots (the far wheel pushes on alone).
    pub thrust_roll_gain: f32,
    /// ... but at least this share of its thrust (0-1).
    pub thrust_roll_min_share: f32,
    /// Time constant (s) of the support estimates' average (`LoadBalance`)
    /// over the standing and the crouch before a jump.
    pub load_balance_tau_s: f32,
    // ---- jumpheight (#17): the thrust sized to the clearance asked (jump_height.rs) ----
    /// The clearance under the wheels the jump is for (m): the 15 cm obstacles
    /// of the seed, which s13/s14/s15 judge. 0 (or less) runs every thrust to
    /// the legs' stop at the hips' limit (0.27 m on the reference robot).
    pub clearance_m: f32,
    /// What the thrust aims above `clearance_m` (m). The take-off speed comes
    /// from the parameter file's masses and is read with the robot's latency,
    /// while the thrust accelerates the body at ~60 m/s²: robots with latency
    /// rise higher than aimed (~8 mm per ms, default campaign), so the margin
    /// is sized on those the cut leaves least, light and of low latency
    /// (robot 4: body ×0.86, 0.7 ms; 0.115 m at a 0.12 m aim, 0.154-0.174 m
    /// at 0.165 m; s13 samples 0-31 cleared 0.154 m at least, 0.208 m median).
    pub clearance_margin_m: f32,
    /// The near leg's easing (`thrust_roll_gain`) also starts once the body
    /// rises at this fraction (0-1) of the take-off speed (`jump_height`): a
    /// thrust cut at the take-off speed ends near the stroke's middle, where
    /// the easing began, and campaign robot 8 (CoM 1.8 cm to the left) landed
    /// rolled 6.3 deg instead of 3.7 deg.
    pub roll_share_speed_fraction: f32,
    // ---- clearance (#17): the thrust sized by the robot's own flights (jump_height::HeightLearner) ----
    /// What the thrust aims above `clearance_m` (m) once a flight has been
    /// timed (`clearance_margin_m` is for the first jump, sized by the
    /// prediction alone), on top of what the lower wheel loses to the body's
    /// roll: the spread that is left is the jump-to-jump one (a push, the
    /// battery), not the robot-to-robot one. The flight read from the contact
    /// estimate rises ~0.01 m less than the wheels clear (s13, robots 1, 14).
    pub learned_margin_m: f32,
    /// How much (0-1) of the miss one flight shows the next cut corrects.
    pub learn_gain: f32,
    /// ... by at most this factor on the take-off speed per flight (≥ 1): a
    /// pushed jump teaches a little, and the cut's timing makes one flight's
    /// reading noisy (at 1.08 a robot alternated 0.176 / 0.214 m, s13 sample 9).
    pub learn_max_step: f32,
    /// The same bound on the first flight (≥ 1), all of whose miss is taken.
    pub learn_first_max_step: f32,
    /// Lower bound on the learned take-off speed scale (dimensionless).
    pub learn_scale_min: f32,
    /// Upper bound on it (dimensionless).
    pub learn_scale_max: f32,
    /// A flight shorter than this (s) teaches nothing (a jump that barely left).
    pub learn_min_flight_s: f32,
    /// The roll at the flight's top (rad) the aim makes up for at most.
    pub learn_max_roll_rad: f32,
    // ---- the take-off's spin ----
    /// The share (0-1) of the balance's wheel torque (its leg-angle and pitch terms) the
    /// wheels give in the thrust. Their torque is a horizontal force at the ground, below
    /// the centre of mass: at the full share, ±2-5 N·m swung the whole robot's pitch
    /// momentum by ±0.08 N·m·s within the 60 ms of the thrust (6 ms latency), and the
    /// lift-off caught it wherever it was (s13 robot 0: 0.086 N·m·s, robot 181: 0.11; both
    /// wheels from rest to `air_wheel_max_rad_s` take up 0.084), which the flight cannot
    /// hold (landing peaks 6-12 deg; 181 fell after a push in the flight added 0.08). 0.65:
    /// s13 robots 0, 64, 102, 159, 174, 181, 182 and 188 land within 6 deg (samples 0-47:
    /// landing peak 90th pct 5.0 -> 4.3 deg, max 9.1 -> 6.1); 0.75 the same but 188 still
    /// fell; 0.5 made landing false positives (s13 robots 4, 22); 0.25 gave up too much of
    /// the balance (pushed robots 19, 89, 182 fell).
    pub thrust_wheel_scale: f32,
}

/// What the jump keeps from the settled crouch (at the thrust's start) for the
/// flight and the landing.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Takeoff {
    /// Horizontal offset of the wheels from the hips, L0·sin θ, mean of both
    /// legs (m): balanced, the wheels are under the centre of mass, so this is
    /// the centre of mass's offset from the hips (body-fixed, it holds in flight).
    pub lean_m: f32,
    /// Body pitch (rad, nose up +) when the thrust began.
    pub pitch_rad: f32,
    /// θ + φ (rad) of the legs when the thrust ended: the flight's target walks
    /// from here to the landing's during the retraction, as a step would jerk
    /// the leg round while the wheels still touch the ground (−8 N·m at once on
    /// a leaning robot threw it forward at 0.35 m/s, spinning at 600 deg/s).
    pub thrust_end_rad: f32,
    /// Forward speed estimate when the thrust began (m/s): the thrust is
    /// vertical, so it is the flight's speed too (the estimate coasting through
    /// the thrust and flight was 0.05-0.09 m/s off, which held as travel).
    pub speed_m_s: f32,
    /// legstop (#17): how much more of the crouch's weight the left wheel
    /// carried than the right, (left − right) / (left + right) of the
    /// support estimates' average over the crouch (dimensionless, see
    /// `LoadBalance`): the side of the centre of mass.
    pub load_imbalance: f32,
}

impl Takeoff {
    /// From the legs' lengths (m) and angles (rad, from the world vertical) and the body pitch (rad).
    pub fn new(legs: &[(f32, f32)], pitch_rad: f32, speed_m_s: f32) -> Takeoff {
        let n = legs.len().max(1) as f32;
        let lean_m = legs.iter().map(|(l0, th)| l0 * sin(*th)).sum::<f32>() / n;
        if lean_m.is_finite() && pitch_rad.is_finite() && speed_m_s.is_finite() {
            Takeoff { lean_m, pitch_rad, thrust_end_rad: 0.0, speed_m_s, load_imbalance: 0.0 }
        } else {
            Takeoff::default()
        }
    }

    /// The leg angle (rad, from the world vertical) that puts the wheels under
    /// the centre of mass at leg length `l0_m` (m), with the lean bounded by
    /// `max_ratio` of the length.
    pub fn theta_at(&self, l0_m: f32, max_ratio: f32) -> f32 {
        let r = self.lean_m / l0_m.max(1e-3);
        if r.is_finite() {
            asin(r.clamp(-max_ratio, max_ratio))
        } else {
            0.0
        }
    }

    /// The flight's target for θ + φ (rad): the leg held to the body, at the
    /// angle that lands it at the balanced lean if the body's pitch is the
    /// take-off's.
    pub fn landing_target_rad(&self, land_l0_m: f32, max_ratio: f32) -> f32 {
        self.theta_at(land_l0_m, max_ratio) + self.pitch_rad
    }

    /// The flight's target for θ + φ (rad) `t_s` into a phase that walks it
    /// over `ramp_s` from the thrust's end to the landing's (a phase after it:
    /// `t_s` ≥ `ramp_s`).
    pub fn flight_target_rad(&self, t_s: f32, ramp_s: f32, land_l0_m: f32, max_ratio: f32) -> f32 {
        self.flight_target_walked_rad(t_s, ramp_s, land_l0_m, max_ratio, 1.0)
    }

    /// The body pitch (rad) the flight holds: `keep` (0-1, `JumpConfig::flight_pitch_keep`) of the take-off's.
    pub fn flight_pitch_rad(&self, keep: f32) -> f32 {
        let keep = if keep.is_finite() { keep.clamp(0.0, 1.0) } else { 1.0 };
        keep * self.pitch_rad
    }

    /// [`Takeoff::flight_target_rad`] that walks only `walk` (0-1) of the way
    /// (`JumpConfig::flight_walk`; 0 holds the lift-off's angle).
    pub fn flight_target_walked_rad(&self, t_s: f32, ramp_s: f32, land_l0_m: f32, max_ratio: f32, walk: f32) -> f32 {
        let walk = if walk.is_finite() { walk.clamp(0.0, 1.0) } else { 0.0 };
        let k = walk * if t_s.is_finite() { (t_s / ramp_s.max(1e-3)).clamp(0.0, 1.0) } else { 1.0 };
        let end = if self.thrust_end_rad.is_finite() { self.thrust_end_rad } else { 0.0 };
        end + k * (self.landing_target_rad(land_l0_m, max_ratio) - end)
    }
}

/// Where the jump's leg lengths sit in the gain schedule's leg-length range,
/// as fractions of it (0: the shortest leg, 1: the longest). They were tuned on
/// the reference robot (range 0.11-0.27 m) as lengths, and are written as
/// those lengths' places in its range, so that the reference robot gets its
/// tuned lengths back to the bit (in f32). On another robot the same fractions
/// keep the crouch at its shortest leg (so the crouch's exit test, 5 mm above
/// the crouch length, can be met) and the thrust, flight and landing lengths
/// the same share of its stroke short of full extension.
pub mod leg_fraction {
    /// The reference robot's gain-schedule range the lengths were tuned in (m).
    const TUNED_MIN_M: f32 = 0.11;
    /// See `TUNED_MIN_M`.
    const TUNED_MAX_M: f32 = 0.27;
    /// Where `l0_m` sits in the tuned range.
    const fn of(l0_m: f32) -> f32 {
        (l0_m - TUNED_MIN_M) / (TUNED_MAX_M - TUNED_MIN_M)
    }
    /// Crouch: the shortest leg the gains were designed for (0.11 m).
    pub const CROUCH: f32 = 0.0;
    /// End of the thrust stroke (0.265 m): ~3 % of the range short of the longest leg.
    pub const THRUST_END: f32 = of(0.265);
    /// In flight after the thrust (0.26 m).
    pub const RETRACT: f32 = of(0.26);
    /// At touchdown (0.24 m): stroke left to cushion the landing.
    pub const LAND: f32 = of(0.24);
    /// Falling off an edge (0.26 m): long legs steepen the rear shanks so they clear it.
    pub const FALL: f32 = of(0.26);
}

/// `fraction` of the way from `l0_min_m` to `l0_max_m` (m).
fn in_range(l0_min_m: f32, l0_max_m: f32, fraction: f32) -> f32 {
    l0_min_m + fraction * (l0_max_m - l0_min_m)
}

/// legstop (#17): the two wheels' support estimates averaged over the crouch
/// (first-order, `tau_s`), for `Takeoff::load_imbalance`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadBalance {
    avg_n: [f32; 2],
    started: bool,
}

impl LoadBalance {
    /// Forgets the average (a new crouch).
    pub fn reset(&mut self) {
        *self = LoadBalance::default();
    }

    /// One period `dt_s` (s) of the support estimates `support_n` (N, left, right).
    pub fn update(&mut self, support_n: [f32; 2], dt_s: f32, tau_s: f32) {
        if !(support_n.iter().all(|s| s.is_finite()) && dt_s.is_finite()) {
            return;
        }
        if !self.started {
            (self.avg_n, self.started) = (support_n, true);
            return;
        }
        let a = (dt_s / tau_s.max(dt_s).max(1e-6)).clamp(0.0, 1.0);
        for (avg, s) in self.avg_n.iter_mut().zip(support_n) {
            *avg += a * (s - *avg);
        }
    }

    /// (left − right) / (left + right) of the averages; 0 without a positive load.
    pub fn imbalance(&self) -> f32 {
        let [l, r] = self.avg_n;
        if l + r > 1.0 {
            ((l - r) / (l + r)).clamp(-1.0, 1.0)
        } else {
            0.0
        }
    }
}

impl Default for JumpConfig {
    /// The compiled-in robot's jump ([`JumpConfig::for_leg_range`] over its gain table).
    fn default() -> Self {
        let g = crate::gains::GAINS;
        JumpConfig::for_leg_range(g.l0_min_m, g.l0_max_m)
    }
}

impl JumpConfig {
    /// The jump of a robot whose gain schedule covers `l0_min_m..=l0_max_m` (m):
    /// the leg lengths from [`leg_fraction`], the rest as tuned on the reference
    /// robot; `ControllerConfig::for_robot` sets the edge push/tuck hip angles
    /// from the robot's five-bar (`edge::edge_hip_poses`).
    pub fn for_leg_range(l0_min_m: f32, l0_max_m: f32) -> Self {
        let at = |f: f32| in_range(l0_min_m, l0_max_m, f);
        JumpConfig {
            crouch_l0_m: at(leg_fraction::CROUCH),
            // 0.57°: wider than the attitude estimate's error on s14's run-up (≤ 0.55°,
            // seeds 0-3), which θ carries: at 0.008 rad an estimate 0.5° off held the
            // thrust back until the wheels met the step (s14, seed 2)
            settle_theta_rad: 0.010,
            crouch_timeout_s: 0.8,
            thrust_end_l0_m: at(leg_fraction::THRUST_END),
            thrust_force_n: 120.0,
            thrust_timeout_s: 0.3,
            retract_l0_m: at(leg_fraction::RETRACT),
            retract_s: 0.12,
            land_l0_m: at(leg_fraction::LAND),
            land_timeout_s: 1.0,
            recover_s: 0.3,
            cooldown_s: 0.8,
            fall_theta_rad: -0.6,
            fall_l0_m: at(leg_fraction::FALL),
            push_min_speed_m_s: 0.45,
            push_min_ground_s: 0.3,
            push_max_speed_m_s: 0.74,
            push_s: 0.15,
            push_phi_rad: [2.987, 1.405],
            tuck_phi_rad: [1.737, 0.555],
            tuck_ramp_s: 0.03,
            push_kp: 40.0,
            push_kd: 0.5,
            air_pitch_start_s: 0.2,
            air_pitch_kp_nm_rad: 3.0,
            air_pitch_kd_nm_s_rad: 0.6,
            air_wheel_max_rad_s: 45.0,
            push_land_theta_rad: -0.45,
            tuck_theta_rad: -0.31,
            flight_kp: 900.0,
            flight_kd: 30.0,
            thrust_max_theta_rad: 0.35,
            settle_max_lean_rad: 0.35,
            land_max_lean_ratio: 0.6,
            crouch_stall_band_m: 0.25 * (l0_max_m - l0_min_m),
            crouch_stalled_rate_m_s: 0.02,
            settle_speed_m_s: 0.1,
            settle_pitch_rate_rad_s: 0.1,
            liftoff_margin_m: 0.1 * (l0_max_m - l0_min_m),
            flight_walk: 0.0,
            thrust_sync_m: 0.02,
            thrust_sync_m_s: 0.5,
            flight_pitch_kp_nm_rad: 3.0,
            flight_pitch_kd_nm_s_rad: 0.6,
            flight_pitch_max_dl0_m_s: 0.3,
            flight_pitch_leg_gain: 5.0,
            flight_pitch_keep: 0.0,
            thrust_roll_gain: 12.0,
            thrust_roll_min_share: 0.2,
            load_balance_tau_s: 0.3,
            clearance_m: 0.15,
            clearance_margin_m: 0.015,
            roll_share_speed_fraction: 0.75,
            learned_margin_m: 0.015,
            learn_gain: 0.5,
            learn_max_step: 1.03,
            learn_first_max_step: 1.08,
            learn_scale_min: 0.8,
            learn_scale_max: 1.3,
            learn_min_flight_s: 0.15,
            learn_max_roll_rad: 0.35,
            thrust_wheel_scale: 0.65,
        }
    }

    /// The thrust on one leg at angle `theta_rad` (rad, from the world vertical),
    /// length `l0_m` (m), VMC Jacobian `j`: (F (N), Tp (N·m)). Tp = −F·L0·tan θ
    /// turns the leg's push, which runs along the leaning leg, into a vertical
    /// one: the perpendicular force Tp/L0 at the wheel cancels F's horizontal
    /// part, so the wheel does not roll out from under the centre of mass and
    /// the ground pushes straight up through it. (The sign is the one measured
    /// in the SIL: with +F·L0·tan θ a robot leaning 8.6° left the ground at
    /// 0.33 m/s instead of 0.04 m/s.) F is as large as the hips give with that
    /// Tp (`torque_margin` × `hip_limit_nm` on the busier hip), at most
    /// `thrust_force_n`.
    pub fn thrust(&self, j: &Jacobian, l0_m: f32, theta_rad: f32, hip_limit_nm: f32, torque_margin: f32) -> (f32, f32) {
        let th = if theta_rad.is_finite() {
            theta_rad.clamp(-self.thrust_max_theta_rad, self.thrust_max_theta_rad)
        } else {
            0.0
        };
        let lever_m = l0_m * sin(th) / cos(th);
        let per_newton = match j.joint_torques(1.0, lever_m) {
            Ok((t1, t4)) => t1.abs().max(t4.abs()),
            Err(_) => return (0.0, 0.0),
        };
        let f = (torque_margin * hip_limit_nm / per_newton.max(1e-3)).min(self.thrust_force_n);
        (f, -f * lever_m)
    }

    /// A leg's share (0-1) of its thrust when it is `lead_m` (m) longer and
    /// `lead_m_s` (m/s) faster extending than the other leg: 1 when it is not
    /// ahead, 0 when it is `thrust_sync_m` (or `thrust_sync_m_s`) ahead.
    pub fn thrust_sync(&self, lead_m: f32, lead_m_s: f32) -> f32 {
        let ahead = lead_m / self.thrust_sync_m.max(1e-4) + lead_m_s / self.thrust_sync_m_s.max(1e-3);
        if ahead.is_finite() {
            1.0 - ahead.clamp(0.0, 1.0)
        } else {
            1.0
        }
    }

    /// legstop (#17): the share (0-1) of its thrust for leg `index` (0 left,
    /// 1 right) at length `l0_m` (m) when the crouch loaded the left wheel by
    /// `load_imbalance` more (see `thrust_roll_gain`); `None` in the stroke's
    /// first half, where `thrust_sync` holds the legs together.
    pub fn roll_share(&self, index: usize, l0_m: f32, load_imbalance: f32) -> Option<f32> {
        if !(l0_m >= 0.5 * (self.crouch_l0_m + self.thrust_end_l0_m)) {
            return None;
        }
        let mine = if index == 0 { load_imbalance } else { -load_imbalance };
        if !mine.is_finite() {
            return Some(1.0);
        }
        Some((1.0 - self.thrust_roll_gain * mine.max(0.0)).clamp(self.thrust_roll_min_share, 1.0))
    }

    /// Whether the crouch has gone as far as it will: the mean leg length
    /// `l0_m` (m) within `tol_m` of the crouch length, or stalled (every leg
    /// slower than `crouch_stalled_rate_m_s`, `leg_rates_m_s`) within
    /// `crouch_stall_band_m` of it.
    pub fn crouch_done(&self, l0_m: f32, tol_m: f32, leg_rates_m_s: &[f32]) -> bool {
        let stalled = leg_rates_m_s.iter().all(|r| r.abs() < self.crouch_stalled_rate_m_s);
        l0_m <= self.crouch_l0_m + tol_m || (stalled && l0_m <= self.crouch_l0_m + self.crouch_stall_band_m)
    }

    /// Whether an edge lift-off at `speed_m_s` (forward), `ground_s` after the
    /// wheels were last airborne, calls for the push.
    pub fn push_wanted(&self, speed_m_s: f32, ground_s: f32) -> bool {
        speed_m_s >= self.push_min_speed_m_s
            && speed_m_s < self.push_max_speed_m_s
            && ground_s >= self.push_min_ground_s
    }

    /// Reaction-wheel torque per wheel (N·m) `t_s` after an edge lift-off, from
    /// the body's pitch and pitch rate (nose up +) and the wheel's rate relative
    /// to its leg (forward +): none before `air_pitch_start_s`, none that spins
    /// the wheel further past `air_wheel_max_rad_s`, 0 for non-finite input.
    pub fn air_pitch_torque(&self, t_s: f32, pitch_rad: f32, pitch_rate_rad_s: f32, wheel_rad_s: f32) -> f32 {
        if !(t_s >= self.air_pitch_start_s) {
            return 0.0;
        }
        let gains = (self.air_pitch_kp_nm_rad, self.air_pitch_kd_nm_s_rad);
        self.reaction_torque(gains, pitch_rad, pitch_rate_rad_s, wheel_rad_s)
    }

    /// Reaction-wheel torque per wheel (N·m) in a jump's flight, from the body's
    /// pitch error to the take-off's and its pitch rate (rad, rad/s, nose up +)
    /// and the wheel's rate relative to its leg (forward +); bounded as
    /// [`JumpConfig::air_pitch_torque`].
    pub fn flight_pitch_torque(&self, pitch_err_rad: f32, pitch_rate_rad_s: f32, wheel_rad_s: f32) -> f32 {
        let gains = (self.flight_pitch_kp_nm_rad, self.flight_pitch_kd_nm_s_rad);
        self.reaction_torque(gains, pitch_err_rad, pitch_rate_rad_s, wheel_rad_s)
    }

    /// −(kp·pitch + kd·rate) (N·m), none that spins the wheel further past
    /// `air_wheel_max_rad_s`, 0 for non-finite input.
    fn reaction_torque(&self, (kp, kd): (f32, f32), pitch_rad: f32, pitch_rate_rad_s: f32, wheel_rad_s: f32) -> f32 {
        // Backward wheel torque turns the body nose-down (reaction).
        let t = -(kp * pitch_rad + kd * pitch_rate_rad_s);
        let spinning_up = t * wheel_rad_s > 0.0;
        if !t.is_finite() || !wheel_rad_s.is_finite() || (spinning_up && wheel_rad_s.abs() > self.air_wheel_max_rad_s) {
            return 0.0;
        }
        t
    }

    /// Leg angle target and its rate (rad, rad/s; from the world vertical) after
    /// an edge push's tuck at body pitch `pitch_rad` (nose up +): square to the
    /// body at `tuck_theta_rad`, or `push_land_theta_rad` if that is further back.
    pub fn push_land_theta(&self, pitch_rad: f32, pitch_rate_rad_s: f32) -> (f32, f32) {
        let square = self.tuck_theta_rad - pitch_rad;
        if square > self.push_land_theta_rad {
            (square, -pitch_rate_rad_s)
        } else {
            (self.push_land_theta_rad, 0.0)
        }
    }

    /// Hip angle targets (φ1, φ4) (rad) `t_s` seconds after an edge lift-off.
    pub fn push_target(&self, t_s: f32) -> [f32; 2] {
        // The tuck target walks over `tuck_ramp_s`: a step would slam the hips
        // into their stops, a jolt the touchdown detector takes for a landing.
        let k = ((t_s - self.push_s) / self.tuck_ramp_s.max(1e-3)).clamp(0.0, 1.0);
        let mut out = self.push_phi_rad;
        for (o, t) in out.iter_mut().zip(self.tuck_phi_rad) {
            *o += k * (t - *o);
        }
        out
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::float_cmp)]
mod tests {
    use super::JumpEvent::*;
    use super::JumpState::*;
    use super::*;

    #[test]
    fn leg_lengths_follow_the_leg_range() {
        let g = crate::gains::GAINS;
        let c = JumpConfig::default();
        let span = g.l0_max_m - g.l0_min_m;
        // The crouch is the shortest leg, so the controller's clamp leaves it as it is.
        assert!((c.crouch_l0_m - g.l0_min_m).abs() < 1e-7);
        for (l, f) in [(c.thrust_end_l0_m, leg_fraction::THRUST_END), (c.land_l0_m, leg_fraction::LAND)] {
            assert!((l - (g.l0_min_m + f * span)).abs() < 1e-6, "{l}");
        }
        assert!(c.crouch_l0_m < c.land_l0_m && c.land_l0_m < c.retract_l0_m && c.retract_l0_m < c.thrust_end_l0_m);
        assert!(c.thrust_end_l0_m < g.l0_max_m);
        // A robot with legs 25 % shorter: every length inside its own range, same order.
        let (lo, hi) = (0.75 * g.l0_min_m, 0.75 * g.l0_max_m);
        let s = JumpConfig::for_leg_range(lo, hi);
        for l in [s.crouch_l0_m, s.thrust_end_l0_m, s.retract_l0_m, s.land_l0_m, s.fall_l0_m] {
            assert!((lo..=hi).contains(&l), "{l} outside [{lo}, {hi}]");
        }
        assert!((s.thrust_end_l0_m - 0.75 * c.thrust_end_l0_m).abs() < 1e-6);
    }

    #[test]
    #[allow(clippy::float_cmp)] // the point: the reference robot's tuned lengths, bit for bit
    fn the_reference_robot_gets_its_tuned_lengths_back() {
        let c = JumpConfig::for_leg_range(0.11, 0.27);
        assert_eq!(
            [c.crouch_l0_m, c.thrust_end_l0_m, c.retract_l0_m, c.land_l0_m, c.fall_l0_m],
            [0.11, 0.265, 0.26, 0.24, 0.26]
        );
    }

    /// A leg of the compiled-in robot at `a` (rad) from its fully folded pose
    /// (φ1 = π − a, φ4 = a: vertical in the body): its length and Jacobian.
    fn leg_at(a: f32) -> (f32, Jacobian) {
        let fb = crate::controller::ControllerConfig::default().robot.five_bar;
        let pose = fb.forward(core::f32::consts::PI - a, a).unwrap();
        (pose.l0_m, fb.jacobian(&pose).unwrap())
    }

    #[test]
    fn the_thrust_turns_a_leaning_push_vertical_within_the_hip_limit() {
        let c = JumpConfig::default();
        let (limit, margin) = (9.0, 0.95);
        let (l0, j) = leg_at(0.4);
        // Upright: all of it along the leg.
        let (f0, tp0) = c.thrust(&j, l0, 0.0, limit, margin);
        assert!(f0 > 0.0 && tp0.abs() < 1e-6, "{f0} {tp0}");
        for theta in [-0.2f32, 0.15, 0.3] {
            let (f, tp) = c.thrust(&j, l0, theta, limit, margin);
            // Tp/L0 cancels F's horizontal part F·sin θ (per cos θ): Tp = −F·L0·tan θ.
            assert!((tp + f * l0 * theta.tan()).abs() < 1e-3 * f, "θ {theta}: F {f} Tp {tp}");
            // Both hips within the margin, the busier one at it (or F at its cap).
            let (t1, t4) = j.joint_torques(f, tp).unwrap();
            let busier = t1.abs().max(t4.abs());
            assert!(busier <= margin * limit + 1e-3, "{busier}");
            assert!((busier - margin * limit).abs() < 1e-3 || (f - c.thrust_force_n).abs() < 1e-3);
        }
        // Beyond the bound the lean is the bound's; bad input gives no thrust.
        let far = c.thrust(&j, l0, 1.0, limit, margin);
        let bound = c.thrust(&j, l0, c.thrust_max_theta_rad, limit, margin);
        assert!((far.0 - bound.0).abs() < 1e-4 && (far.1 - bound.1).abs() < 1e-4);
        assert_eq!(c.thrust(&j, l0, f32::NAN, limit, margin).1, 0.0);
    }

    #[test]
    fn the_landing_puts_the_wheels_under_the_centre_of_mass() {
        let c = JumpConfig::default();
        // Crouched at 0.11 m leaning 0.15 rad (wheels 16 mm behind the hips).
        let t = Takeoff::new(&[(0.11, 0.15), (0.11, 0.15)], 0.02, 0.05);
        assert!((t.lean_m - 0.11 * 0.15f32.sin()).abs() < 1e-6);
        assert!((t.theta_at(0.11, c.land_max_lean_ratio) - 0.15).abs() < 1e-4);
        // The same offset under a longer leg is a smaller angle.
        let land = t.theta_at(c.land_l0_m, c.land_max_lean_ratio);
        assert!((c.land_l0_m * land.sin() - t.lean_m).abs() < 1e-5 && land < 0.15 && land > 0.0);
        // Flight: from the thrust's end to the landing's θ + φ over the ramp.
        let t = Takeoff { thrust_end_rad: 0.1, ..t };
        let target = t.landing_target_rad(c.land_l0_m, c.land_max_lean_ratio);
        assert!((target - (land + 0.02)).abs() < 1e-6);
        assert!((t.flight_target_rad(0.0, c.retract_s, c.land_l0_m, c.land_max_lean_ratio) - 0.1).abs() < 1e-6);
        let end = t.flight_target_rad(c.retract_s, c.retract_s, c.land_l0_m, c.land_max_lean_ratio);
        assert!((end - target).abs() < 1e-6);
        // An impossible lean is bounded; bad measurements give the upright default.
        let wide = Takeoff::new(&[(0.2, 1.5)], 0.0, 0.0).theta_at(0.11, c.land_max_lean_ratio);
        assert!((wide - c.land_max_lean_ratio.asin()).abs() < 1e-4);
        assert_eq!(Takeoff::new(&[(0.11, f32::NAN)], 0.0, 0.0), Takeoff::default());
        assert_eq!(Takeoff::new(&[(0.11, 0.1)], 0.0, f32::INFINITY), Takeoff::default());
    }

    #[test]
    #[allow(clippy::float_cmp)] // the shares at the ends are returned, not computed
    fn the_leg_ahead_gives_up_its_thrust_until_the_other_catches_up() {
        let c = JumpConfig::default();
        assert_eq!(c.thrust_sync(0.0, 0.0), 1.0, "level: all of it");
        assert_eq!(c.thrust_sync(-0.01, -0.2), 1.0, "behind: all of it");
        assert!((c.thrust_sync(0.5 * c.thrust_sync_m, 0.0) - 0.5).abs() < 1e-6);
        assert!((c.thrust_sync(0.0, 0.5 * c.thrust_sync_m_s) - 0.5).abs() < 1e-6);
        assert_eq!(c.thrust_sync(c.thrust_sync_m, 0.0), 0.0, "a full lead: none");
        assert_eq!(c.thrust_sync(0.0, 2.0 * c.thrust_sync_m_s), 0.0);
        assert_eq!(c.thrust_sync(f32::NAN, 0.0), 1.0, "bad input: the plain thrust");
    }

    #[test]
    #[allow(clippy::float_cmp)] // held: the lift-off's angle is returned as it is
    fn the_flight_holds_the_lift_off_angle_unless_told_to_walk() {
        let c = JumpConfig::default();
        let t = Takeoff { thrust_end_rad: 0.2, ..Takeoff::new(&[(0.11, 0.15)], 0.0, 0.0) };
        let (land, ramp) = (c.land_l0_m, c.retract_s);
        assert_eq!(t.flight_target_walked_rad(ramp, ramp, land, c.land_max_lean_ratio, c.flight_walk), 0.2);
        let walked = t.flight_target_walked_rad(ramp, ramp, land, c.land_max_lean_ratio, 1.0);
        assert!((walked - t.landing_target_rad(land, c.land_max_lean_ratio)).abs() < 1e-6);
        let half = t.flight_target_walked_rad(ramp, ramp, land, c.land_max_lean_ratio, 0.5);
        assert!((half - 0.5 * (0.2 + walked)).abs() < 1e-6);
        assert_eq!(t.flight_target_walked_rad(ramp, ramp, land, c.land_max_lean_ratio, f32::NAN), 0.2);
    }

    #[test]
    fn a_crouch_that_stalls_near_its_length_is_done() {
        let c = JumpConfig::default();
        let tol = 0.005;
        assert!(c.crouch_done(c.crouch_l0_m + 0.5 * tol, tol, &[-0.3, -0.3]), "reached");
        let stuck = c.crouch_l0_m + 0.5 * c.crouch_stall_band_m;
        assert!(!c.crouch_done(stuck, tol, &[-0.3, -0.001]), "still shortening");
        assert!(c.crouch_done(stuck, tol, &[0.001, -0.001]), "stalled at a stop");
        assert!(!c.crouch_done(c.crouch_l0_m + 2.0 * c.crouch_stall_band_m, tol, &[0.0, 0.0]), "not crouched at all");
    }

    #[test]
    fn a_whole_jump() {
        let path = [Requested, Crouched, Extended, Retracted, TouchedDown, Elapsed, Elapsed];
        let states: [JumpState; 7] = {
            let mut s = Idle;
            path.map(|e| {
                s = s.on(e);
                s
            })
        };
        assert_eq!(states, [Crouch, Thrust, Retract, Land, Recover, Cooldown, Idle]);
    }

    #[test]
    #[allow(clippy::float_cmp)] // at the ends the targets are copies, not computed
    fn edge_push_only_at_walking_speed_then_tuck() {
        let c = JumpConfig::default();
        let settled_s = 10.0;
        assert!(c.push_wanted(0.5, settled_s));
        assert!(!c.push_wanted(0.5, 0.1), "a landing's bounce, not an edge");
        assert!(!c.push_wanted(0.5, f32::NAN));
        assert!(!c.push_wanted(1.0, settled_s), "fast enough to clear the edge without it");
        assert!(!c.push_wanted(0.0, settled_s), "lifted up, not rolling off an edge");
        assert!(!c.push_wanted(-0.5, settled_s));
        assert!(!c.push_wanted(f32::NAN, settled_s));
        assert_eq!(c.push_target(0.0), c.push_phi_rad);
        assert_eq!(c.push_target(c.push_s), c.push_phi_rad);
        // Then the targets walk to the tuck over tuck_ramp_s, and stay there.
        let mid = c.push_target(c.push_s + 0.5 * c.tuck_ramp_s);
        for ((m, p), t) in mid.iter().zip(c.push_phi_rad).zip(c.tuck_phi_rad) {
            assert!((m - 0.5 * (p + t)).abs() < 1e-4, "{m} {p} {t}");
        }
        assert_eq!(c.push_target(c.push_s + c.tuck_ramp_s), c.tuck_phi_rad);
        assert_eq!(c.push_target(10.0), c.tuck_phi_rad);
        // Push: rear thigh back (φ1 large), front thigh down; tuck: legs forward.
        assert!(c.push_phi_rad[0] > c.tuck_phi_rad[0] && c.push_phi_rad[1] > c.tuck_phi_rad[1]);
    }

    #[test]
    #[allow(clippy::float_cmp)] // the zeros and the bound are returned, not computed
    fn reaction_wheels_only_after_the_tuck_and_below_their_speed_bound() {
        let c = JumpConfig::default();
        let late_s = c.air_pitch_start_s + 0.01;
        assert_eq!(
            c.air_pitch_torque(c.air_pitch_start_s - 0.01, 0.3, 1.0, 0.0),
            0.0,
            "the push and tuck own the legs"
        );
        // Nose-up pitch and rate: backward torque (it turns the body nose-down).
        let t = c.air_pitch_torque(late_s, 0.3, 1.0, 0.0);
        assert!((t + (c.air_pitch_kp_nm_rad * 0.3 + c.air_pitch_kd_nm_s_rad)).abs() < 1e-5, "{t}");
        // A wheel already spinning backward past the bound gets no more of it ...
        assert_eq!(c.air_pitch_torque(late_s, 0.3, 1.0, -(c.air_wheel_max_rad_s + 1.0)), 0.0);
        // ... but torque that slows it is still given.
        assert!(c.air_pitch_torque(late_s, -0.3, -1.0, -(c.air_wheel_max_rad_s + 1.0)) > 0.0);
        for bad in [f32::NAN, f32::INFINITY] {
            assert_eq!(c.air_pitch_torque(late_s, bad, 0.0, 0.0), 0.0);
            assert_eq!(c.air_pitch_torque(late_s, 0.0, 0.0, bad), 0.0);
        }
        assert_eq!(c.air_pitch_torque(f32::NAN, 0.3, 0.0, 0.0), 0.0);
    }

    #[test]
    #[allow(clippy::float_cmp)] // the zeros are returned, not computed
    fn in_a_jumps_flight_the_wheels_turn_the_body_back_to_its_take_off_pitch() {
        let c = JumpConfig::default();
        // Nose-up of the take-off's pitch and turning further nose-up: backward torque.
        let t = c.flight_pitch_torque(0.1, 0.5, 0.0);
        assert!((t + (c.flight_pitch_kp_nm_rad * 0.1 + c.flight_pitch_kd_nm_s_rad * 0.5)).abs() < 1e-6, "{t}");
        assert!(t < 0.0);
        assert!(c.flight_pitch_torque(-0.1, -0.5, 0.0) > 0.0);
        // The wheel's speed range is the bound: no torque past it, torque that slows it is given.
        assert_eq!(c.flight_pitch_torque(0.1, 0.5, -(c.air_wheel_max_rad_s + 1.0)), 0.0);
        assert!(c.flight_pitch_torque(-0.1, -0.5, -(c.air_wheel_max_rad_s + 1.0)) > 0.0);
        for bad in [f32::NAN, f32::INFINITY] {
            assert_eq!(c.flight_pitch_torque(bad, 0.0, 0.0), 0.0);
            assert_eq!(c.flight_pitch_torque(0.0, bad, 0.0), 0.0);
            assert_eq!(c.flight_pitch_torque(0.1, 0.0, bad), 0.0);
        }
        assert!(c.flight_pitch_kp_nm_rad > 0.0 && c.flight_pitch_kd_nm_s_rad > 0.0);
        assert!(c.flight_pitch_max_dl0_m_s > 0.0);
        // The pitch held: level by default, the take-off's at keep 1, bad keep as the take-off's.
        let t = Takeoff::new(&[(0.11, 0.1)], 0.07, 0.0);
        assert_eq!(t.flight_pitch_rad(c.flight_pitch_keep), c.flight_pitch_keep * 0.07);
        assert_eq!(t.flight_pitch_rad(1.0), 0.07);
        assert_eq!(t.flight_pitch_rad(2.0), 0.07);
        assert_eq!(t.flight_pitch_rad(f32::NAN), 0.07);
        assert_eq!(t.flight_pitch_rad(0.0), 0.0);
    }

    #[test]
    #[allow(clippy::float_cmp)] // the zeros and the bound are returned, not computed
    fn after_the_tuck_the_legs_are_square_to_the_body_but_not_too_far_ahead() {
        let c = JumpConfig::default();
        // Level body: the tuck's angle, following the body's rate.
        let (theta, rate) = c.push_land_theta(0.0, 0.5);
        assert!((theta - c.tuck_theta_rad).abs() < 1e-6 && (rate + 0.5).abs() < 1e-6);
        // Far nose-up: held in the world at the bound, the wheels under the hips.
        let (theta, rate) = c.push_land_theta(0.6, 1.0);
        assert_eq!((theta, rate), (c.push_land_theta_rad, 0.0));
        assert!(c.push_land_theta_rad < c.tuck_theta_rad);
    }

    #[test]
    fn touchdown_only_while_landing_and_abort() {
        // Retracting yanks the wheels up, which the support estimate can
        // mistake for ground contact: only Land listens for touchdown.
        assert_eq!(Retract.on(TouchedDown), Retract);
        assert_eq!(Land.on(TouchedDown), Recover);
        for s in JumpState::ALL {
            assert_eq!(s.on(Abort), Idle, "{}", s.name());
        }
    }

    #[test]
    fn events_out_of_order_change_nothing() {
        assert_eq!(Cooldown.on(Requested), Cooldown, "no jump during cooldown");
        assert_eq!(Crouch.on(Requested), Crouch);
        assert_eq!(Thrust.on(TouchedDown), Thrust);
        assert_eq!(Idle.on(TouchedDown), Idle);
        assert_eq!(Idle.on(Elapsed), Idle);
        assert_eq!(Crouch.on(Elapsed), Crouch);
        for (i, s) in JumpState::ALL.iter().enumerate() {
            assert_eq!(s.code() as usize, i);
            assert_eq!(s.in_flight(), matches!(s, Retract | Land));
        }
    }
}
