//! The jump's scheduling in the controller: the request gate, the jump machine's
//! events and what each transition records, and the height learner's
//! observation of the flight. Runs once a period after the mode events
//! ([`Controller::schedule_jump`]); the laws read the resulting [`JumpState`].

use super::{
    flight_odometry, jump, jump_gate, jump_height, Command, Controller, Estimate, JumpEvent, JumpState, LegState, Mode,
};

/// Body pitch (rad), pitch rate (rad/s) and forward speed estimate (m/s).
type Motion = (f32, f32, f32);

impl Controller {
    /// The jump's hooks of one period: the request waits at the gate until the
    /// robot is calm, the machine advances, and the flight is timed for the
    /// next thrust's aim.
    pub(super) fn schedule_jump(&mut self, cmd: &Command, est: &Estimate, dt_s: f32) {
        let motion = (est.att.pitch_rad, est.att.pitch_rate_rad_s, est.v_est_m_s);
        // A jump asked for during a push waits for it to be over (jump_gate.rs).
        let gate = jump_gate::Motion {
            speed_m_s: est.v_est_m_s,
            pitch_rate_rad_s: est.att.pitch_rate_rad_s,
            roll_rate_rad_s: est.att.roll_rate_rad_s,
            grounded: self.contact_est.iter().all(|e| e.grounded),
        };
        let edge = cmd.jump && !self.prev_jump && gate.grounded && self.jump == JumpState::Idle;
        let idle = self.mode == Mode::Balance && self.jump == JumpState::Idle;
        let start = self.jump_gate.update(&self.cfg.jump_gate, edge, idle, &gate, dt_s);
        self.update_jump(cmd.jump, start, &est.legs, motion, dt_s);
        // Each flight, timed, sets the next thrust's aim (jump_height.rs).
        let rising = est.legs.map(|l| l.map(|l| (l.pose.l0_m, l.dl0_m_s, l.theta_rad)));
        let (state, airborne, roll_rad) = (self.jump, est.airborne, est.att.roll_rad);
        let period = jump_height::Period { state, legs: &rising, airborne, roll_rad, dt_s };
        self.jump_height.observe(&self.cfg.jump, &self.cfg.robot, &period);
    }

    /// Advances the jump machine: a request is honoured only when balancing
    /// with both wheels down; leaving balance aborts the jump.
    /// `start`: the request, held through a push, may start the jump now (jump_gate.rs).
    fn update_jump(&mut self, request: bool, start: bool, legs: &[Option<LegState>; 2], motion: Motion, dt_s: f32) {
        let (pitch_rad, _, _) = motion;
        // The gate owns the rising edge: this is the request's last value.
        self.prev_jump = request;
        let jc = self.cfg.jump;
        self.jump_time_s += dt_s;
        let grounded = self.contact_est.iter().all(|e| e.grounded);
        let touched = self.contact_est.iter().any(|e| e.grounded);
        let l0 = legs.iter().flatten().map(|l| 0.5 * l.pose.l0_m).sum::<f32>();
        // The load on each wheel standing and crouching sets the thrust's roll share.
        if grounded && matches!(self.jump, JumpState::Idle | JumpState::Crouch) {
            let support_n = self.contact_est.map(|e| e.support_n);
            self.load_balance.update(support_n, dt_s, jc.load_balance_tau_s);
        }
        // Only a lift-off after the thrust began counts (a fast crouch can
        // unload the wheels for a moment too).
        if !matches!(self.jump, JumpState::Thrust | JumpState::Retract | JumpState::Land) {
            self.jump_left_ground = false;
        } else if !touched {
            self.jump_left_ground = true;
        }
        let event = self.jump_event(start, grounded, touched, legs, motion, l0);
        // The legs' angle to the body at lift-off, taken before the extension stop's jolt.
        if self.jump == JumpState::Thrust && l0 < jc.thrust_end_l0_m - jc.liftoff_margin_m {
            self.takeoff.thrust_end_rad = mean_world_theta_rad(legs, pitch_rad);
        }
        if let Some(e) = event {
            let next = self.jump.on(e);
            self.enter_jump_state(next, legs, motion);
        }
    }

    /// This period's event of the jump machine, if any. `l0` is the legs' mean length (m).
    fn jump_event(
        &self,
        start: bool,
        grounded: bool,
        touched: bool,
        legs: &[Option<LegState>; 2],
        motion: Motion,
        l0: f32,
    ) -> Option<JumpEvent> {
        let (pitch_rad, pitch_rate_rad_s, speed_m_s) = motion;
        let (jc, law) = (self.cfg.jump, self.cfg.law);
        let t = self.jump_time_s;
        let rising = legs.map(|l| l.map(|l| (l.pose.l0_m, l.dl0_m_s, l.theta_rad)));
        if self.mode != Mode::Balance {
            return Some(JumpEvent::Abort);
        }
        match self.jump {
            JumpState::Idle if start && grounded => Some(JumpEvent::Requested),
            // Thrust only from a settled crouch: with ~300 N through the legs,
            // a leg angle of 0.03 rad is enough to tumble the robot in flight.
            JumpState::Crouch
                if (jc.crouch_done(
                    l0 - self.crouch_lift_m(),
                    law.crouch_done_tol_m,
                    &legs.map(|l| l.map_or(0.0, |l| l.dl0_m_s)),
                ) && settled(legs, jc.settle_theta_rad, law.settle_horizon_s, jc.settle_max_lean_rad)
                    && (speed_m_s - self.v_ref_m_s).abs() < jc.settle_speed_m_s
                    && pitch_rate_rad_s.abs() < jc.settle_pitch_rate_rad_s)
                    || t > jc.crouch_timeout_s =>
            {
                // A crouch that timed out thrusts only from a pose it can push
                // vertically from, else the jump is dropped: a robot still
                // rocking at -38 deg thrust into a fall.
                let upright = pitch_rad.abs() < jc.settle_max_lean_rad
                    && legs.iter().all(|l| l.is_some_and(|l| l.theta_rad.abs() < jc.settle_max_lean_rad));
                Some(if upright { JumpEvent::Crouched } else { JumpEvent::Abort })
            }
            JumpState::Thrust if l0 >= jc.thrust_end_l0_m || t > jc.thrust_timeout_s => Some(JumpEvent::Extended),
            // Or once the body rises as fast as the clearance asked needs (jump_height.rs).
            JumpState::Thrust
                if jump_height::fast_enough(&jc, &self.cfg.robot, &self.jump_height.aim(&jc), &rising) =>
            {
                Some(JumpEvent::Extended)
            }
            // Touchdown counts once the wheels were seen in the air; a jump
            // that never left the ground ends after a while in Land.
            // The retraction itself fools the support estimate for a moment
            // (the wheel is yanked up): touchdown is looked for in Land only.
            JumpState::Land if touched && self.jump_left_ground => Some(JumpEvent::TouchedDown),
            JumpState::Land if (!self.jump_left_ground && t > law.land_no_liftoff_s) || t > jc.land_timeout_s => {
                Some(JumpEvent::TouchedDown)
            }
            JumpState::Retract if t > jc.retract_s => Some(JumpEvent::Retracted),
            JumpState::Recover if t > jc.recover_s => Some(JumpEvent::Elapsed),
            JumpState::Cooldown if t > jc.cooldown_s => Some(JumpEvent::Elapsed),
            _ => None,
        }
    }

    /// Into `next`: what the thrust and the crouch start from, and the phase clock.
    fn enter_jump_state(&mut self, next: JumpState, legs: &[Option<LegState>; 2], motion: Motion) {
        let (pitch_rad, _, speed_m_s) = motion;
        if next == JumpState::Thrust && self.jump != JumpState::Thrust {
            // Where the wheels stand under the centre of mass, for the landing.
            let poses = legs.map(|l| l.map_or((1.0, 0.0), |l| (l.pose.l0_m, l.theta_rad)));
            self.takeoff = jump::Takeoff::new(&poses, pitch_rad, speed_m_s);
            // The load imbalance the thrust shares its roll by: a rolled crouch's
            // as it stood (and its length difference), else the one measured.
            if self.jump_roll.rolled() {
                self.takeoff.load_imbalance = self.jump_roll.imbalance();
                self.jump_roll.thrust_begins(legs.map(|l| l.map_or(0.0, |l| l.pose.l0_m)));
            } else {
                self.takeoff.load_imbalance = self.load_balance.imbalance();
            }
            self.takeoff.thrust_end_rad = mean_world_theta_rad(legs, pitch_rad);
            // The centre of mass's speed: the hips' less the legs' swing.
            let n = legs.iter().flatten().count().max(1) as f32;
            let hip_rel = legs.iter().flatten().map(|l| l.hip_rel_m_s).sum::<f32>() / n;
            let share = flight_odometry::swing_mass_share(&self.cfg.robot);
            self.jump_odometry.begin(self.wheel_spins, speed_m_s - share * hip_rel);
        }
        if next == JumpState::Crouch && self.jump == JumpState::Idle {
            // The home and the offset the robot stands at, and the load it stands with.
            self.jump_home.begin(&self.cfg.jump_home, self.x_m, self.x_ref_m);
            self.jump_roll.begin(self.load_balance.imbalance());
        }
        if next != self.jump {
            self.jump = next;
            self.jump_time_s = 0.0;
        }
    }

    /// How far (m) the rolled crouch keeps the mean leg length above the crouch length.
    pub(super) fn crouch_lift_m(&self) -> f32 {
        self.jump_roll.crouch_lift_m(&self.cfg.jump_roll, self.cfg.robot.half_track_m)
    }
}

/// The known legs' mean angle in the world, θ + pitch (rad).
fn mean_world_theta_rad(legs: &[Option<LegState>; 2], pitch_rad: f32) -> f32 {
    let n = legs.iter().flatten().count().max(1) as f32;
    legs.iter().flatten().map(|l| l.theta_rad + pitch_rad).sum::<f32>() / n
}

/// Both legs still (|θ̇|·`horizon_s` below `tol_rad`) and leaning less than
/// `max_lean_rad`: a leaning robot balances leaning, and the thrust pushes
/// vertically from there.
fn settled(legs: &[Option<LegState>; 2], tol_rad: f32, horizon_s: f32, max_lean_rad: f32) -> bool {
    legs.iter()
        .all(|l| l.is_some_and(|l| l.theta_rad.abs() < max_lean_rad && (horizon_s * l.dtheta_rad_s).abs() < tol_rad))
}
