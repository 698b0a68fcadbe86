//! The lockstep: the firmware image in simavr in the controller's place
//! in the host runner's loop (spherebot_sim::run::simulate_image: its
//! plant, decoupled or 3D by the scenario's `[plant] kind`, Ξ(t),
//! setpoints, rows, metrics and divergence), the chip run to the end of
//! each RK4 step, which a self-re-arming cycle timer marks on its clock.
//!
//! Time. simavr counts cycles at 16 MHz; a watchdog reset zeroes the count
//! and drops the timers, so the bench keeps a monotonic base and re-arms.
//! The robot is held still at its initial pose until the firmware first
//! closes the loop (its run LED, PB5, rises after the period's sensor
//! burst); its t = 0 is that burst, as a host simulation samples at t = 0,
//! and the run loop catches up over the steps from there to the LED (the
//! outputs are still off then).
//!
//! Each step: the PWM registers → what drives the actuators, the run
//! loop's RK4 step, the encoder edges toward the plant's angle; each
//! sensor burst: the MPU6050's registers from the plant's truth
//! (spherebot_sim::run::Probe). Two chains, by the scenario:
//! - without `[hardware]`/`[estimation]` (the test image's stand-ins): the
//!   stand-in actuator's torques then the scenario's actuator limits, the
//!   encoder on x5, the `[sensor]` model's states through the stand-in
//!   scaling;
//! - with both (the Nano image, the chain): the servo's horn and the motor's
//!   duty ([`crate::actuators::Models`]) through the run loop's servo and
//!   motor models of `[hardware]`, the encoder on the motor's angle α at
//!   the motor's counts, and the raw words of `[estimation]`'s IMU model
//!   (spherebot_sim::imu) from the box's specific force and rates.
//!   The report adds the estimator's error (telemetry x̂ against the state
//!   at that period's burst) and the torque mapping's error (the torque
//!   delivered over each period against the one the firmware asked for).
//!
//! The telemetry is decoded as it leaves the UART; commands go in through
//! the UART's input.

use crate::actuators::{self, Models, Pwm};
use crate::encoder::Encoder;
use crate::mpu6050::{Health, Mpu6050};
use crate::simavr::{self, ioctl, state, twi, Avr, CLOCK_HZ};
use simavr_ffi as ffi;
use spherebot_core::State;
use spherebot_link::board::PERIOD_MS;
use spherebot_link::{
    faults, Command, Decoder, Message, Mode, Poll, Session, Setpoint, Telemetry, Uplink,
    COMMAND_FRAME_MAX, UPLINK_FRAME_MAX,
};
use spherebot_sim::imu::Imu;
use spherebot_sim::log::{Divergence, Row};
use spherebot_sim::metrics::Metrics;
use spherebot_sim::onboard::{ErrorStats, OnboardReport};
use spherebot_sim::run::{Columns, Drive, Image as ImageInLoop, Probe};
use spherebot_sim::runner::run_image_scenario;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sensor::Sensor;
use spherebot_sim::sink::KeptRows;
use std::collections::{HashMap, VecDeque};
use std::ffi::c_void;
use std::path::Path;

/// A UART byte this long after the previous one starts a new frame, cycles
/// (bytes of a frame follow each other every ~1 400 cycles; frames are ≥ 2 ms apart).
const FRAME_GAP: u64 = 16_000;

/// Spacing of the encoder edges when the shaft is ahead by several counts, cycles.
const EDGE_SPACING: u64 = 200;
/// The firmware must close the loop within this much simulated time from
/// power-on (or from the script's `start_at`), s.
const START_TIMEOUT: f64 = 2.0;
/// Mixed into the `[sensor]` seed for the still robot's draws before the
/// loop closes.
const STILL_SEED: u64 = 0x5717_1100;
/// One control period, cycles.
pub const PERIOD_CYCLES: u64 = CLOCK_HZ * PERIOD_MS as u64 / 1000;
/// PORTB data-space address; PB5 is the run LED, PB4 the awake probe.
const PORTB: usize = 0x25;
const RUN_LED: u8 = 1 << 5;

/// What the PC side does during a run: the PC is spherebot-link's
/// [`Session`], the one `spherebot telemetry` drives, given Start, the
/// scenario's setpoints as they change and the commands below; and the
/// faults of the tests. Times are plant times, s, unless said otherwise.
#[derive(Clone, Debug)]
pub struct Script {
    /// Start is asked for from this time on the chip's clock (s since
    /// power-on; the plant waits at its initial state until the loop
    /// closes); 0: at once (sent when the firmware is first heard).
    pub start_at: f64,
    /// The scenario's `[reference]` setpoints go to the session as they
    /// change (on by default).
    pub setpoints: bool,
    /// At this time on the chip's clock (s since power-on), these command
    /// frames back to back in one burst straight into the UART, outside the
    /// session (a PC that does not pace its frames, or sends what the
    /// session would refuse).
    pub burst: Option<(f64, Vec<Command>)>,
    /// The sensor NACKs its address over [from, to).
    pub nack: Option<(f64, f64)>,
    /// The sensor's data registers freeze over [from, to).
    pub frozen: Option<(f64, f64)>,
    /// Sends the test-hang command (firmware feature `test-hang`) at this time.
    pub hang_at: Option<f64>,
    /// Sends the test-panic command (the same feature) at this time.
    pub panic_at: Option<f64>,
    /// `SetGain { index, value }` commands, each sent once at its time
    /// (time, index, value), in order.
    pub gains: Vec<(f64, u8, f32)>,
    /// The PC stops sending from this time on.
    pub link_silent_from: Option<f64>,
}

impl Default for Script {
    fn default() -> Self {
        Self {
            start_at: 0.0,
            setpoints: true,
            burst: None,
            nack: None,
            frozen: None,
            hang_at: None,
            panic_at: None,
            gains: Vec::new(),
            link_silent_from: None,
        }
    }
}

/// A PC on the far side of the UART (the pseudo-terminal of
/// [`crate::pty`]): it gets every byte the firmware sends and is polled once
/// per plant step for bytes to the firmware.
pub trait Peer {
    /// A byte the firmware sent.
    fn received(&mut self, byte: u8);
    /// Appends to `out` the bytes for the firmware; `cycle` is the monotonic
    /// simulated cycle.
    fn poll(&mut self, cycle: u64, out: &mut VecDeque<u8>);
}

/// One decoded telemetry frame and when it arrived.
#[derive(Clone, Copy, Debug)]
pub struct Received {
    /// Monotonic cycle of its last byte.
    pub cycle: u64,
    /// Plant time then, s (negative before the plant started).
    pub t: f64,
    /// Monotonic cycle of the last sensor burst before the frame's first
    /// byte: the burst of the frame's own period.
    pub burst: u64,
    /// The frame.
    pub frame: Telemetry,
}

/// One period as seen on the awake probe (PB4, D12).
#[derive(Clone, Copy, Debug)]
pub struct Awake {
    /// Monotonic cycle of the rising edge.
    pub start: u64,
    /// Cycles until the falling edge.
    pub cycles: u64,
}

/// Everything a run produced.
pub struct Run {
    /// Rows every `output_period` (plant time from 0).
    pub rows: Vec<Row>,
    /// The metrics of `spherebot simulate`, accumulated at every step.
    pub metrics: Metrics,
    /// `Some` when the plant left its valid range.
    pub diverged: Option<Divergence>,
    /// Telemetry frames in arrival order.
    pub telemetry: Vec<Received>,
    /// Awake intervals, in order.
    pub awake: Vec<Awake>,
    /// Monotonic cycles at which the chip was reset by its watchdog.
    pub resets: Vec<u64>,
    /// Plant time and whether the outputs were off (motor off, servo
    /// neutral) at each change of that.
    pub safe_changes: Vec<(f64, bool)>,
    /// Per period: cycles from the sensor burst to the first change of the
    /// PWM registers (the computation delay), when they changed.
    pub delays: Vec<u64>,
    /// Monotonic cycle of the plant's t = 0.
    pub start_cycle: u64,
    /// Simulated cycles in all.
    pub cycles: u64,
    /// The firmware's register writes to the MPU6050 (configuration).
    pub mpu_writes: Vec<(u8, u8)>,
    /// WHO_AM_I reads.
    pub identity_reads: u32,
    /// Bursts read.
    pub bursts: u64,
    /// The data space at the end (for the stack high-water mark).
    pub ram: Vec<u8>,
    /// Bytes of garbage or CRC failures on the telemetry link.
    pub link_errors: u32,
    /// The estimation chain was on (the scenario's `[hardware]` and `[estimation]`).
    pub onboard: bool,
}

/// The estimation chain's bench side: the IMU model, the PWM's drive, and
/// what the report needs per period (keyed by the period's burst cycle).
struct OnboardSim {
    imu: Imu,
    models: Models,
    /// The last drive's saturations (servo, motor).
    last_saturated: [bool; 2],
    delivered: [f64; 2],
    steps: u32,
    saturated: [bool; 2],
    /// Per period: the mean delivered torque and whether (servo, motor) saturated.
    delivered_by_burst: HashMap<u64, ([f64; 2], [bool; 2])>,
    truth_by_burst: HashMap<u64, State<f64>>,
}

/// The state the callbacks share; boxed, reached only through a raw pointer.
struct World {
    avr: *mut ffi::avr_t,
    twi_in: *mut ffi::avr_irq_t,
    uart_in: *mut ffi::avr_irq_t,
    encoder_pins: [*mut ffi::avr_irq_t; 2],
    base: u64,
    scenario: Scenario,
    /// The stand-in's `[sensor]` model (of the states the plant gives it).
    sensor: Sensor,
    step_cycles: u64,
    started: bool,
    /// The loop did not close in time.
    timed_out: bool,
    start_cycle: u64,
    // devices
    mpu: Mpu6050,
    last_burst: u64,
    /// A burst started: its data registers wait for the plant's truth.
    burst_pending: bool,
    onboard: Option<OnboardSim>,
    last_byte: u64,
    frame_burst: u64,
    encoder: Encoder,
    edge_armed: bool,
    last_pwm: Option<Pwm>,
    pwm_changed_since_burst: bool,
    delays: Vec<u64>,
    safe: Option<bool>,
    safe_changes: Vec<(f64, bool)>,
    // serial
    /// Everything the image sends (the chain image's boot and calibration
    /// frames beside its telemetry).
    decoder: Decoder<Uplink, UPLINK_FRAME_MAX>,
    telemetry: Vec<Received>,
    latest: Option<Telemetry>,
    outbox: VecDeque<u8>,
    script: Script,
    peer: Option<Box<dyn Peer>>,
    /// The scripted PC: spherebot-link's session and the commands queued for it.
    session: Session,
    queue: VecDeque<Command>,
    /// The scenario's setpoint last queued, and one not yet sent.
    queued_setpoint: Option<Setpoint<f32>>,
    pending_setpoint: Option<Setpoint<f32>>,
    start_queued: bool,
    burst_sent: bool,
    hang_sent: bool,
    gains_sent: usize,
    /// The `[sensor]` model for the still robot before the loop closes
    /// (a sensor held still is noisy too; its own draws, so that the run's
    /// are the host's from t = 0).
    still_sensor: Sensor,
    // timing
    awake_level: bool,
    awake_rise: u64,
    awake: Vec<Awake>,
    resets: Vec<u64>,
}

impl World {
    fn now(&self) -> u64 {
        // SAFETY: the chip outlives the world's use.
        self.base + unsafe { (*self.avr).cycle }
    }

    fn plant_time(&self, cycle: u64) -> f64 {
        if self.started {
            (cycle as f64 - self.start_cycle as f64) / CLOCK_HZ as f64
        } else {
            -1.0
        }
    }

    fn data(&self) -> &[u8] {
        // SAFETY: ramend + 1 bytes of data space.
        unsafe { std::slice::from_raw_parts((*self.avr).data, usize::from((*self.avr).ramend) + 1) }
    }

    fn send(&mut self, c: Command) {
        let mut buf = [0u8; COMMAND_FRAME_MAX];
        if let Ok(n) = c.encode(&mut buf) {
            self.outbox.extend(&buf[..n]);
        }
    }

    /// The chip's monotonic clock, ms (the session's).
    fn clock_ms(&self) -> u64 {
        self.now() / (CLOCK_HZ / 1000)
    }

    /// The scenario's (x1d, θ̇d) at t.
    fn setpoint(&self, t: f64) -> [f64; 2] {
        let s = &self.scenario;
        [s.reference_lean.at(t), s.reference_velocity.at(t)]
    }

    /// The angle the encoder measures: x5 (stand-in) or the motor's α.
    fn encoder_angle(&self, probe: &dyn Probe) -> f64 {
        match self.onboard {
            Some(_) => probe.joints().motor,
            None => probe.observed()[4],
        }
    }

    /// The burst that started (flagged by the bus): the period that ended
    /// is closed, the data registers are filled from the plant's truth.
    fn burst(&mut self, probe: &mut dyn Probe) {
        let now = self.last_burst;
        match &mut self.onboard {
            Some(o) => {
                let raw = if self.started {
                    o.truth_by_burst.insert(now, probe.estimated());
                    let s = probe.signals();
                    o.imu.read_ideal(s.specific_force, s.gyro)
                } else {
                    let s = probe.signals();
                    o.imu.read_ideal(s.specific_force, s.gyro)
                };
                self.mpu.sample_raw(&raw);
            }
            None => {
                let y = if self.started {
                    self.sensor.measure(&probe.observed())
                } else {
                    self.still_sensor.measure(&probe.observed())
                };
                self.mpu.sample(&y);
            }
        }
    }

    /// A burst starts (on the bus): the period that ended is closed.
    fn burst_started(&mut self) {
        let now = self.now();
        let previous = self.last_burst;
        self.last_burst = now;
        self.pwm_changed_since_burst = false;
        self.burst_pending = true;
        if let Some(o) = &mut self.onboard {
            if o.steps > 0 {
                let n = f64::from(o.steps);
                let mean = [o.delivered[0] / n, o.delivered[1] / n];
                o.delivered_by_burst.insert(previous, (mean, o.saturated));
            }
            o.delivered = [0.0; 2];
            o.steps = 0;
            o.saturated = [false; 2];
        }
    }

    /// The offered command was taken: the pending setpoint if there was one.
    fn take_offered(&mut self) {
        if self.pending_setpoint.take().is_none() {
            self.queue.pop_front();
        }
    }

    /// The PC's side, once per step: heartbeats, scripted faults, commands out.
    fn pc(&mut self, t: f64) {
        // Taken and put back rather than cloned: no allocation per step.
        let s = std::mem::take(&mut self.script);
        let in_window = |w: Option<(f64, f64)>| w.is_some_and(|(a, b)| t >= a && t < b);
        self.mpu.health = if in_window(s.nack) {
            Health::Nack
        } else if in_window(s.frozen) {
            Health::Frozen
        } else {
            Health::Ok
        };
        let link_up = s.link_silent_from.is_none_or(|from| t < from);
        if link_up {
            let clock = self.now() as f64 / CLOCK_HZ as f64;
            if s.setpoints {
                // The scenario's setpoint when it changes (before the start:
                // its value at t = 0); only the newest waits to be sent.
                let [lean, velocity] = self.setpoint(t.max(0.0)).map(|v| v as f32);
                let sp = Setpoint { lean, velocity };
                if self.queued_setpoint != Some(sp) {
                    self.queued_setpoint = Some(sp);
                    self.pending_setpoint = Some(sp);
                }
            }
            if !self.start_queued && clock >= s.start_at {
                self.start_queued = true;
                self.queue.push_back(Command::Start);
            }
            for (at, index) in [(s.hang_at, 255), (s.panic_at, 254)] {
                if let Some(at) = at {
                    if self.started && t >= at && !self.hang_sent {
                        self.hang_sent = true;
                        self.queue.push_back(Command::SetGain { index, value: 0.0 });
                    }
                }
            }
            while let Some(&(at, index, value)) = s.gains.get(self.gains_sent) {
                if !(self.started && t >= at) {
                    break;
                }
                self.gains_sent += 1;
                self.queue.push_back(Command::SetGain { index, value });
            }
            if let Some((at, commands)) = &s.burst {
                if !self.burst_sent && clock >= *at {
                    self.burst_sent = true;
                    for c in commands {
                        self.send(*c);
                    }
                }
            }
            // The setpoint first: the scenario's reference is in force
            // when the loop closes.
            let offered = self
                .pending_setpoint
                .map(Command::Setpoint)
                .or_else(|| self.queue.front().copied());
            let ms = self.clock_ms();
            match self.session.poll(ms, offered.as_ref()) {
                Poll::Send { command, queued } => {
                    if queued {
                        self.take_offered();
                    }
                    self.send(command);
                }
                Poll::Refused(_) => self.take_offered(),
                Poll::Wait | Poll::StartUnanswered => {}
            }
        }
        let now = self.now();
        if let Some(peer) = self.peer.as_mut() {
            peer.poll(now, &mut self.outbox);
        }
        // simavr's UART input FIFO takes a command frame at once.
        while let Some(b) = self.outbox.pop_front() {
            // SAFETY: the UART's input IRQ of the live chip.
            unsafe { simavr::raise(self.uart_in, u32::from(b)) };
        }
        self.script = s;
    }
}

/// Every plant step on the chip's clock: the PWM registers (the
/// computation delay, the outputs' safety), the run LED before the loop
/// closes, and the PC's side. The plant itself is stepped by the run loop
/// (spherebot_sim::run::simulate_image) between the chip's steps.
unsafe extern "C" fn on_step(_: *mut ffi::avr_t, when: u64, param: *mut c_void) -> u64 {
    // SAFETY: `param` is the boxed world, alive while the chip runs.
    let w = unsafe { &mut *(param as *mut World) };
    let now = w.base + when;
    let pwm = actuators::read(w.data());
    if w.last_pwm.is_some_and(|p| p != pwm) && !w.pwm_changed_since_burst {
        w.pwm_changed_since_burst = true;
        if w.started {
            w.delays.push(now - w.last_burst);
        }
    }
    w.last_pwm = Some(pwm);
    if !w.started {
        if w.data()[PORTB] & RUN_LED != 0 {
            // The loop closed at the last burst: t = 0 there; the run loop
            // catches up to now with the outputs off until then.
            w.started = true;
            w.start_cycle = w.last_burst;
            let behind = (now - w.start_cycle) / w.step_cycles;
            w.pc(w.plant_time(now));
            return w.start_cycle + (behind + 1) * w.step_cycles - w.base;
        }
        let from = if w.script.start_at.is_finite() {
            w.script.start_at
        } else {
            0.0
        };
        if now as f64 / CLOCK_HZ as f64 > from + START_TIMEOUT {
            w.timed_out = true;
        }
        w.pc(-1.0);
        return when + w.step_cycles;
    }
    let safe = pwm.is_safe();
    if w.safe != Some(safe) {
        w.safe = Some(safe);
        let t = w.plant_time(now);
        w.safe_changes.push((t, safe));
    }
    let t = w.plant_time(now);
    w.pc(t);
    when + w.step_cycles
}

unsafe extern "C" fn on_edge(_: *mut ffi::avr_t, when: u64, param: *mut c_void) -> u64 {
    // SAFETY: as in on_step.
    let w = unsafe { &mut *(param as *mut World) };
    match w.encoder.next_edge() {
        Some((pin, level)) => {
            // SAFETY: the port D pin IRQ of the live chip.
            unsafe { simavr::raise(w.encoder_pins[pin], u32::from(level)) };
            if w.encoder.target != w.encoder.emitted {
                return when + EDGE_SPACING;
            }
            w.edge_armed = false;
            0
        }
        None => {
            w.edge_armed = false;
            0
        }
    }
}

unsafe extern "C" fn on_twi(_: *mut ffi::avr_irq_t, value: u32, param: *mut c_void) {
    // SAFETY: as in on_step.
    let w = unsafe { &mut *(param as *mut World) };
    let (msg, addr, data) = twi::unpack(value);
    let (reply, burst) = w.mpu.on_message(msg, addr, data);
    if burst {
        w.burst_started();
    }
    if let Some(r) = reply {
        // SAFETY: the TWI input IRQ of the live chip.
        unsafe { simavr::raise(w.twi_in, r) };
    }
}

unsafe extern "C" fn on_uart(_: *mut ffi::avr_irq_t, value: u32, param: *mut c_void) {
    // SAFETY: as in on_step.
    let w = unsafe { &mut *(param as *mut World) };
    if let Some(peer) = w.peer.as_mut() {
        peer.received(value as u8);
    }
    let now = w.now();
    if now - w.last_byte > FRAME_GAP {
        w.frame_burst = w.last_burst;
    }
    w.last_byte = now;
    w.decoder.push(value as u8);
    while let Some(message) = w.decoder.next_message() {
        let Uplink::Telemetry(frame) = message else {
            continue;
        };
        let cycle = w.now();
        let t = w.plant_time(cycle);
        let ms = w.clock_ms();
        w.session.received(&frame, ms);
        w.latest = Some(frame);
        w.telemetry.push(Received {
            cycle,
            t,
            burst: w.frame_burst,
            frame,
        });
    }
}

unsafe extern "C" fn on_awake(_: *mut ffi::avr_irq_t, value: u32, param: *mut c_void) {
    // SAFETY: as in on_step.
    let w = unsafe { &mut *(param as *mut World) };
    let level = value & 1 != 0;
    if level == w.awake_level {
        return;
    }
    w.awake_level = level;
    let now = w.now();
    if level {
        w.awake_rise = now;
    } else if w.awake_rise > 0 {
        w.awake.push(Awake {
            start: w.awake_rise,
            cycles: now - w.awake_rise,
        });
    }
}

/// The chip and the world its callbacks share, as the run loop's image.
struct Board {
    /// `None` once finished (the chip dropped before the world).
    avr: Option<Avr>,
    world: *mut World,
    /// simavr's cycle at the last instruction (a reset zeroes it).
    last: u64,
    port_d: u32,
}

impl Board {
    fn w(&mut self) -> &mut World {
        // SAFETY: the world is live while the board is, and only reached
        // from callbacks inside `Avr::step`, never during this borrow.
        unsafe { &mut *self.world }
    }

    fn raise_encoder(&mut self) {
        let avr = self.avr.as_ref().expect("live chip");
        // SAFETY: `world` is live; port D pins of the live chip.
        unsafe {
            let (a, b) = (*self.world).encoder.levels();
            simavr::raise(avr.irq(self.port_d, 2), u32::from(a));
            simavr::raise(avr.irq(self.port_d, 3), u32::from(b));
        }
    }

    /// Instructions (or sleeps to the next event) until the monotonic
    /// clock reaches `until` (or the loop closes, with `to_start`); a
    /// watchdog reset taken care of; a burst's registers filled from
    /// `probe`. The fast path is one chip step and three reads.
    fn run_until(
        &mut self,
        until: u64,
        to_start: bool,
        probe: &mut dyn Probe,
    ) -> Result<(), String> {
        let avr = self.avr.as_ref().expect("live chip").raw();
        loop {
            // SAFETY: the live chip; the world is reached by its callbacks
            // only inside avr_run, and by this loop only between its calls.
            let (st, c) = unsafe { (ffi::avr_run(avr), (*avr).cycle) };
            if st == state::CRASHED {
                return Err("the firmware crashed in simavr".to_string());
            }
            if st == state::DONE {
                return Err("the firmware stopped (sleep with interrupts off)".to_string());
            }
            if c < self.last {
                self.reset();
            }
            self.last = c;
            // SAFETY: as above.
            let w = unsafe { &mut *self.world };
            if w.burst_pending {
                w.burst_pending = false;
                w.burst(probe);
            }
            if w.base + c >= until || (to_start && (w.started || w.timed_out)) {
                return Ok(());
            }
        }
    }

    /// After a watchdog reset (simavr's cycle count went back): a
    /// monotonic base, the timers and the pins again.
    fn reset(&mut self) {
        let avr = self.avr.as_ref().expect("live chip");
        {
            // A reset: a monotonic base, the timers and the pins again.
            let raw = avr.raw();
            avr.quiet_uart();
            let last = self.last;
            let param = self.world as *mut c_void;
            let w = self.w();
            w.base += last;
            let base = w.base;
            w.resets.push(base);
            let step_cycles = w.step_cycles;
            let next = if w.started {
                let done = (w.base - w.start_cycle) / step_cycles + 1;
                w.start_cycle + done * step_cycles
            } else {
                w.base + step_cycles
            };
            w.edge_armed = false;
            // SAFETY: re-arming our timer on the live chip with the live world.
            unsafe { ffi::avr_cycle_timer_register(raw, next - base, Some(on_step), param) };
            self.raise_encoder();
        }
    }

    /// The chip and the world apart, the chip gone: the world's records
    /// and the data space at the end.
    fn finish(mut self) -> (Box<World>, u64, Vec<u8>) {
        let avr = self.avr.take().expect("live chip");
        let cycles = avr.cycle();
        let ram = avr.data().to_vec();
        drop(avr);
        // SAFETY: the chip is gone; the world is ours again.
        let w = unsafe { Box::from_raw(std::mem::replace(&mut self.world, std::ptr::null_mut())) };
        (w, cycles, ram)
    }
}

impl Drop for Board {
    fn drop(&mut self) {
        drop(self.avr.take());
        if !self.world.is_null() {
            // SAFETY: the chip is gone; nothing else holds the world.
            drop(unsafe { Box::from_raw(self.world) });
        }
    }
}

impl ImageInLoop for Board {
    fn switch_on(&mut self, probe: &mut dyn Probe) -> Result<(), String> {
        while !self.w().started {
            if self.w().timed_out {
                let w = self.w();
                let bits = w.latest.map_or(0, |f| f.faults);
                let names: Vec<_> = spherebot_link::fault_names(bits).collect();
                return Err(format!(
                    "the firmware did not close the loop within {START_TIMEOUT} s of power-on (telemetry frames: {}, last mode: {:?}, faults 0x{bits:04X}: {})",
                    w.telemetry.len(),
                    w.latest.map(|f| f.mode),
                    if names.is_empty() { "none".to_string() } else { names.join(", ") }
                ));
            }
            self.run_until(u64::MAX, true, probe)?;
        }
        Ok(())
    }

    fn run_to(&mut self, t: f64, probe: &mut dyn Probe) -> Result<Drive, String> {
        let w = self.w();
        let until = w.start_cycle + (t * CLOCK_HZ as f64).round() as u64;
        // The torques of the step that ended, for the report.
        if let Some(o) = &mut w.onboard {
            let tau = probe.torque();
            o.delivered[0] += tau[0];
            o.delivered[1] += tau[1];
            o.steps += 1;
            o.saturated[0] |= o.last_saturated[0];
            o.saturated[1] |= o.last_saturated[1];
        }
        // The encoder follows the plant at the step's start.
        let angle = w.encoder_angle(probe);
        w.encoder.follow(angle);
        if w.encoder.target != w.encoder.emitted && !w.edge_armed {
            w.edge_armed = true;
            let raw = w.avr;
            // SAFETY: our own timer on the live chip with the live world.
            unsafe {
                ffi::avr_cycle_timer_register(raw, 1, Some(on_edge), self.world as *mut c_void)
            };
        }
        if self.w().now() < until {
            self.run_until(until, false, probe)?;
        }
        let w = self.w();
        let pwm = w.last_pwm.unwrap_or_else(|| actuators::read(w.data()));
        Ok(match &mut w.onboard {
            None => Drive::Torque(pwm.torque()),
            Some(o) => {
                // SAFETY: ramend + 1 bytes of the live chip's data space, read only.
                let data = unsafe {
                    std::slice::from_raw_parts((*w.avr).data, usize::from((*w.avr).ramend) + 1)
                };
                let c = o.models.drive(data);
                o.last_saturated = [c.servo_saturated, c.motor_saturated];
                Drive::Actuators {
                    horn: c.horn,
                    duty: c.duty,
                }
            }
        })
    }

    fn columns(&self) -> Option<Columns> {
        // SAFETY: as in `w`, read only.
        let w = unsafe { &*self.world };
        w.latest.as_ref().map(Columns::of_telemetry)
    }
}

/// Runs `scenario` with the firmware image `elf` in the loop.
pub fn run(elf: &Path, scenario: &Scenario, script: Script) -> Result<Run, String> {
    run_with_peer(elf, scenario, script, None)
}

/// [`run`] with `peer` on the UART besides the bench's own PC side. The
/// plant (decoupled or 3D, by the scenario's `[plant] kind`), Ξ(t), the
/// setpoints, the rows, the metrics and the divergence are the host
/// runner's (spherebot_sim::run::simulate_image); the image takes the
/// controller's place.
pub fn run_with_peer(
    elf: &Path,
    scenario: &Scenario,
    script: Script,
    peer: Option<Box<dyn Peer>>,
) -> Result<Run, String> {
    let avr = Avr::load(elf)?;
    let step_cycles = (scenario.step * CLOCK_HZ as f64).round() as u64;
    if step_cycles == 0 || (step_cycles as f64 / CLOCK_HZ as f64 - scenario.step).abs() > 1e-12 {
        return Err(format!(
            "step: {} s is not a whole number of 16 MHz cycles",
            scenario.step
        ));
    }
    let onboard = match (scenario.onboard.hardware, scenario.onboard.estimation) {
        (None, None) => None,
        (Some(hw), Some(e)) => Some(OnboardSim {
            imu: Imu::new(e.imu, scenario.robot.gravity, scenario.robot.shell_radius),
            models: Models::new(&hw),
            last_saturated: [false; 2],
            delivered: [0.0; 2],
            steps: 0,
            saturated: [false; 2],
            delivered_by_burst: HashMap::new(),
            truth_by_burst: HashMap::new(),
        }),
        _ => {
            return Err(
                "the Nano image (the chain) needs both [hardware] and [estimation] (the test image neither)"
                    .into(),
            )
        }
    };
    let counts = scenario
        .onboard
        .hardware
        .map(|hw| hw.motor.counts_per_revolution);
    // The encoder's origin: the angle it reads at the initial state.
    let initial_angle = {
        let plant = spherebot_sim::run::plant_for(scenario).map_err(|e| e.to_string())?;
        match onboard {
            Some(_) => plant.joints().motor,
            None => plant.observed()[4],
        }
    };
    let twi_irq = ioctl(b't', b'w', b'i', 0);
    let port_d = ioctl(b'i', b'o', b'g', b'D');
    let port_b = ioctl(b'i', b'o', b'g', b'B');
    let world = Box::new(World {
        avr: avr.raw(),
        twi_in: avr.irq(twi_irq, ffi::TWI_IRQ_INPUT as i32),
        uart_in: avr.irq(ioctl(b'u', b'a', b'r', b'0'), ffi::UART_IRQ_INPUT as i32),
        encoder_pins: [avr.irq(port_d, 2), avr.irq(port_d, 3)],
        base: 0,
        sensor: Sensor::new(scenario.sensor.clone()),
        step_cycles,
        started: false,
        timed_out: false,
        start_cycle: 0,
        mpu: Mpu6050::new(),
        last_burst: 0,
        burst_pending: false,
        last_byte: 0,
        frame_burst: 0,
        encoder: {
            let mut e = counts.map_or_else(Encoder::default, Encoder::with_counts);
            e.follow(initial_angle);
            e.emitted = e.target;
            e
        },
        onboard,
        edge_armed: false,
        last_pwm: None,
        pwm_changed_since_burst: true,
        delays: Vec::new(),
        safe: None,
        safe_changes: Vec::new(),
        decoder: Decoder::new(),
        telemetry: Vec::new(),
        latest: None,
        outbox: VecDeque::new(),
        script,
        peer,
        session: Session::new(),
        queue: VecDeque::new(),
        queued_setpoint: None,
        pending_setpoint: None,
        start_queued: false,
        burst_sent: false,
        hang_sent: false,
        gains_sent: 0,
        still_sensor: Sensor::new(spherebot_sim::sensor::SensorModel {
            seed: scenario.sensor.seed ^ STILL_SEED,
            ..scenario.sensor.clone()
        }),
        awake_level: false,
        awake_rise: 0,
        awake: Vec::new(),
        resets: Vec::new(),
        scenario: scenario.clone(),
    });
    let param = Box::into_raw(world) as *mut c_void;
    // SAFETY: the world stays alive until the board drops the chip.
    unsafe {
        avr.notify(avr.irq(twi_irq, ffi::TWI_IRQ_OUTPUT as i32), on_twi, param);
        avr.notify(
            avr.irq(ioctl(b'u', b'a', b'r', b'0'), ffi::UART_IRQ_OUTPUT as i32),
            on_uart,
            param,
        );
        avr.notify(avr.irq(port_b, 4), on_awake, param);
        avr.timer_at(step_cycles, on_step, param);
    }
    let mut board = Board {
        avr: Some(avr),
        world: param as *mut World,
        last: 0,
        port_d,
    };
    board.raise_encoder();
    let mut rows = KeptRows::all();
    let result = run_image_scenario(scenario, &mut board, &mut rows);
    let (w, cycles, ram) = board.finish();
    let result = result.map_err(|e| e.to_string())?;
    let mut metrics = result.metrics;
    if let Some(o) = &w.onboard {
        metrics.onboard = Some(onboard_report(o, &w.telemetry));
    }
    Ok(Run {
        rows: rows.into_rows(),
        metrics,
        diverged: result.log.diverged,
        telemetry: w.telemetry,
        awake: w.awake,
        resets: w.resets,
        safe_changes: w.safe_changes,
        delays: w.delays,
        start_cycle: w.start_cycle,
        cycles: w.base + cycles,
        mpu_writes: w.mpu.writes,
        identity_reads: w.mpu.identity_reads,
        bursts: w.mpu.bursts,
        ram,
        link_errors: w.decoder.stats().crc_errors
            + w.decoder.stats().dropped_bytes
            + w.decoder.stats().malformed,
        onboard: w.onboard.is_some(),
    })
}

/// The estimator's and the torque mapping's errors over the frames of the
/// closed loop (mode running, estimate ready), as `simulate`'s `onboard`.
fn onboard_report(o: &OnboardSim, telemetry: &[Received]) -> OnboardReport {
    let mut estimation = vec![Vec::new(); 8];
    let mut torque = vec![Vec::new(); 2];
    let (mut servo_saturated, mut motor_saturated) = (0, 0);
    for r in telemetry {
        let f = &r.frame;
        if r.t < 0.0 || f.mode != Mode::Running || f.faults & faults::ESTIMATE_NOT_READY != 0 {
            continue;
        }
        if let Some(x) = o.truth_by_burst.get(&r.burst) {
            for (i, e) in estimation.iter_mut().enumerate() {
                e.push(f64::from(f.state[i]) - x[i]);
            }
        }
        if let Some((mean, saturated)) = o.delivered_by_burst.get(&r.burst) {
            for (ch, e) in torque.iter_mut().enumerate() {
                e.push(mean[ch] - f64::from(f.torque[ch]));
            }
            servo_saturated += u64::from(saturated[0]);
            motor_saturated += u64::from(saturated[1]);
        }
    }
    OnboardReport {
        estimation_error: Some(ErrorStats::of(&estimation)),
        torque_error: Some(ErrorStats::of(&torque)),
        servo_saturated,
        motor_saturated,
    }
}
