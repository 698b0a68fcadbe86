//! The lockstep: the image on unicorn's Cortex-M4 with [`crate::nrf`]'s
//! peripherals, and spherebot's decoupled plant, on one 64 MHz clock.
//!
//! Time. Every instruction executed is one cycle (a CPI-1 model of the
//! Cortex-M4F; the real core takes more for loads, branches and
//! FP divides, so awake times here are a lower bound: see
//! docs/FIRMWARE.md). When the loop calls `spherebot_idle` the bench skips
//! the clock to the next peripheral event. The plant takes one RK4 step
//! per scenario `step` of that clock, with the outputs the PWMs hold.
//!
//! The chain: the MPU6050's words from the plant's truth through
//! spherebot-sim's IMU model (`[estimation]`), sampled when the burst
//! starts; the encoder on α = γ_b + x5 at the motor's counts; the servo
//! (spherebot-sim's model) on PWM0's pulse, taken at each 20 ms frame's
//! start; the motor (spherebot-sim's DC motor) on PWM1's duty and the
//! direction pin. Before the loop first closes (the run LED, P0.13,
//! rising) the robot is held still at its initial pose, as `simulate`
//! calibrates before t = 0; the plant's t = 0 is that period's burst.
//!
//! The PC is spherebot-link's [`Session`]: Start and the scenario's
//! setpoints, heartbeats, over UARTE0's RX line at 115 200 Bd.

use crate::elf::Image;
use crate::nrf::{self, Periph, CLOCK_HZ, UART_BYTE};
use spherebot_core::controller::Faults;
use spherebot_core::{Plant, State};
use spherebot_link::{
    faults, Command, Decoder, Message, Poll, Session, Setpoint, Telemetry, TELEMETRY_FRAME,
};
use spherebot_sim::dc_motor::DcMotor;
use spherebot_sim::disturbance;
use spherebot_sim::imu::{joints, Imu};
use spherebot_sim::integrator::rk4_step_from;
use spherebot_sim::log::{bad_state, Divergence, Row};
use spherebot_sim::metrics::Metrics;
use spherebot_sim::runner::accumulator_for;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::servo::Servo;
use std::collections::VecDeque;
use unicorn_engine::unicorn_const::{Arch, Mode as UcMode, Prot};
use unicorn_engine::{RegisterARM, Unicorn};

/// RAM: 256 KiB at 0x2000_0000.
const RAM: (u64, u64) = (0x2000_0000, 0x4_0000);
/// Flash: 1 MiB at 0.
const FLASH: (u64, u64) = (0, 0x10_0000);
/// The image's vector table (after the Arduino bootloader).
const VECTORS: u64 = 0x1_0000;
/// The painted stack's byte (the image's PAINT).
const PAINT: u8 = 0xA5;
/// The loop must close within this much simulated time from power-on, s.
const START_TIMEOUT: f64 = 3.0;

/// What a run asks of the PC side and the bench.
#[derive(Clone, Debug, Default)]
pub struct Script {
    /// Plant times, s, over which the MPU6050 does not acknowledge.
    pub nack: Option<(f64, f64)>,
    /// Plant time, s, from which the PC stops sending (the link is lost).
    pub silent_from: Option<f64>,
    /// Plant time, s, at which SetGain 255 is sent (a test-hang image hangs).
    pub hang_at: Option<f64>,
}

/// One telemetry frame with the plant time its last byte left the UART.
#[derive(Clone, Debug)]
pub struct Received {
    /// Plant time, s (negative before the loop closed).
    pub t: f64,
    /// The frame.
    pub frame: Telemetry,
}

/// One awake interval (the D12 probe high).
#[derive(Clone, Copy, Debug)]
pub struct Awake {
    /// Its start, cycles since power-on.
    pub at: u64,
    /// Instructions (= cycles in this model) from rise to fall.
    pub instructions: u64,
}

/// What a run gives.
#[derive(Debug)]
pub struct Run {
    /// The image's identity.
    pub identity: String,
    /// Metrics over the plant's run, as `simulate`'s.
    pub metrics: Metrics,
    /// Rows every output period.
    pub rows: Vec<Row>,
    /// Every telemetry frame.
    pub telemetry: Vec<Received>,
    /// Every awake interval after the loop closed.
    pub awake: Vec<Awake>,
    /// Burst start to the next PWM write, cycles, per running period.
    pub read_to_pwm: Vec<u64>,
    /// Flash and static RAM of the image, bytes.
    pub flash: u64,
    /// Static RAM, bytes.
    pub static_ram: u64,
    /// The deepest stack, bytes (painted RAM changed).
    pub stack: u64,
    /// Watchdog resets (cycle).
    pub resets: Vec<u64>,
    /// Peripheral addresses the image touched that are not modelled.
    pub unmodelled: Vec<u64>,
    /// Bytes lost on RX (receiver off), frames the decoder dropped.
    pub link_errors: u64,
    /// Instructions executed in all.
    pub instructions: u64,
    /// The plant closed its loop (the run LED rose).
    pub started: bool,
}

/// The CPU's view of the world: the peripherals, and the emulation's flags.
struct Cpu {
    p: Periph,
    idle: u64,
    idle_hit: bool,
    /// The next resume starts at the idle function: do not stop there again.
    resume_idle: bool,
    instructions: u64,
    /// The emulation stops once the clock reaches this cycle.
    stop_at: u64,
    /// A stop asked for (by a peripheral), made at the next instruction
    /// outside an IT block.
    want_stop: bool,
    /// The end of the IT block being executed (a stop inside one would
    /// lose its condition state on resuming).
    it_end: u64,
}

/// EasyDMA's reads of RAM through unicorn.
struct UcMem<'a, 'b>(&'a mut Unicorn<'b, Cpu>);
impl nrf::Dma for UcMem<'_, '_> {
    fn read(&mut self, addr: u64, buf: &mut [u8]) {
        if self.0.mem_read(addr, buf).is_err() {
            buf.fill(0);
        }
    }
}

/// The peripherals out of the CPU's data for a callback, with `f`; the
/// bytes EasyDMA wrote go to RAM after it.
fn with_periph<R>(uc: &mut Unicorn<'_, Cpu>, f: impl FnOnce(&mut Periph, &mut UcMem) -> R) -> R {
    let mut p = std::mem::take(&mut uc.get_data_mut().p);
    let r = {
        let mut mem = UcMem(uc);
        f(&mut p, &mut mem)
    };
    for (a, b) in p.dma_out.drain(..) {
        let _ = uc.mem_write(a, &[b]);
    }
    if p.burst_pending {
        uc.get_data_mut().want_stop = true;
    }
    uc.get_data_mut().p = p;
    r
}

/// The machine: CPU, memories, peripherals.
fn machine<'a>(image: &Image) -> Result<Unicorn<'a, Cpu>, String> {
    let e = |what: &str, err: unicorn_engine::unicorn_const::uc_error| {
        format!("unicorn: {what}: {err:?}")
    };
    let cpu = Cpu {
        p: Periph::default(),
        idle: image.idle,
        idle_hit: false,
        resume_idle: false,
        instructions: 0,
        stop_at: 0,
        want_stop: false,
        it_end: 0,
    };
    let mut uc = Unicorn::new_with_data(Arch::ARM, UcMode::THUMB | UcMode::MCLASS, cpu)
        .map_err(|x| e("open", x))?;
    uc.ctl_set_cpu_model(unicorn_engine::ArmCpuModel::CORTEX_M4 as i32)
        .map_err(|x| e("cpu model", x))?;
    uc.mem_map(FLASH.0, FLASH.1, Prot::READ | Prot::EXEC)
        .map_err(|x| e("flash", x))?;
    uc.mem_map(RAM.0, RAM.1, Prot::ALL)
        .map_err(|x| e("ram", x))?;
    // FICR, UICR: erased flash.
    uc.mem_map(0x1000_0000, 0x2000, Prot::READ)
        .map_err(|x| e("ficr", x))?;
    uc.mem_write(0x1000_0000, &[0xFF; 0x2000])
        .map_err(|x| e("ficr", x))?;
    for (a, d) in &image.segments {
        uc.mem_write(*a, d).map_err(|x| e("load", x))?;
    }
    for (base, size) in [(0x4000_0000u64, 0x4_0000u64), (0x5000_0000, 0x1000)] {
        uc.mmio_map(
            base,
            size,
            Some(move |uc: &mut Unicorn<'_, Cpu>, off: u64, size: usize| {
                with_periph(uc, |p, _| p.read(&[], base + off, size))
            }),
            Some(
                move |uc: &mut Unicorn<'_, Cpu>, off: u64, size: usize, v: u64| {
                    with_periph(uc, |p, mem| p.write(mem, base + off, size, v))
                },
            ),
        )
        .map_err(|x| e("mmio", x))?;
    }
    // The system control space (SCB, NVIC, SysTick, the FPU's CPACR): no
    // interrupt is enabled by the image; writes are taken, reads are 0.
    uc.mmio_map(
        0xE000_0000,
        0x10_0000,
        Some(|_: &mut Unicorn<'_, Cpu>, _: u64, _: usize| 0u64),
        Some(|_: &mut Unicorn<'_, Cpu>, _: u64, _: usize, _: u64| {}),
    )
    .map_err(|x| e("scs", x))?;
    let it_end = it_blocks(image);
    uc.add_code_hook(
        FLASH.0,
        FLASH.1,
        move |uc: &mut Unicorn<'_, Cpu>, addr: u64, _| {
            let c = uc.get_data_mut();
            c.instructions += 1;
            c.p.now += 1;
            if let Some(&end) = it_end.get((addr / 2) as usize) {
                if end != 0 {
                    c.it_end = u64::from(end);
                    return;
                }
            }
            if addr < c.it_end {
                return;
            }
            if c.p.now >= c.stop_at || std::mem::take(&mut c.want_stop) {
                let _ = uc.emu_stop();
            } else if addr == c.idle {
                if c.resume_idle {
                    c.resume_idle = false;
                } else {
                    c.idle_hit = true;
                    let _ = uc.emu_stop();
                }
            }
        },
    )
    .map_err(|x| e("hook", x))?;
    reset_cpu(&mut uc)?;
    Ok(uc)
}

/// For every halfword of flash that may be an IT instruction (0xBFxy,
/// mask y ≠ 0), the end of its block (the next 1..4 instructions; the
/// mask's lowest set bit says how many); 0 elsewhere. A halfword in data
/// or in the middle of a 32-bit instruction is never executed as one.
fn it_blocks(image: &Image) -> Vec<u32> {
    let mut flash = vec![0u8; FLASH.1 as usize];
    for (a, d) in &image.segments {
        if *a + d.len() as u64 <= FLASH.1 {
            flash[*a as usize..*a as usize + d.len()].copy_from_slice(d);
        }
    }
    let half = |a: usize| u16::from_le_bytes([flash[a], flash[a + 1]]);
    let mut ends = vec![0u32; FLASH.1 as usize / 2];
    for a in (0..flash.len() - 16).step_by(2) {
        let h = half(a);
        if h & 0xFF00 == 0xBF00 && h & 0xF != 0 {
            let n = 4 - (h & 0xF).trailing_zeros() as usize;
            let mut b = a + 2;
            for _ in 0..n {
                b += if half(b) >> 11 >= 0b11101 { 4 } else { 2 };
            }
            ends[a / 2] = b as u32;
        }
    }
    ends
}

/// SP and PC from the vector table (a reset).
fn reset_cpu(uc: &mut Unicorn<'_, Cpu>) -> Result<(), String> {
    let mut v = [0u8; 8];
    uc.mem_read(VECTORS, &mut v).map_err(|x| format!("{x:?}"))?;
    let sp = u32::from_le_bytes(v[..4].try_into().unwrap());
    let pc = u32::from_le_bytes(v[4..].try_into().unwrap());
    uc.reg_write(RegisterARM::SP, u64::from(sp))
        .map_err(|x| format!("{x:?}"))?;
    uc.reg_write(RegisterARM::PC, u64::from(pc & !1))
        .map_err(|x| format!("{x:?}"))?;
    Ok(())
}

/// The plant and its actuators' models.
struct World {
    scenario: Scenario,
    plant: Plant<f64>,
    x: State<f64>,
    still: State<f64>,
    imu: Imu,
    servo: Servo,
    motor: DcMotor,
    counts_per_rad: f64,
    /// The servo horn of the current 20 ms frame; None when no pulse.
    horn: Option<f64>,
    frame_index: u64,
    last_torque: [f64; 2],
    /// Steps taken; the plant's t = k·step.
    k: u64,
    /// The cycle of the plant's t = 0 (the closing period's burst).
    origin: Option<u64>,
    diverged: Option<Divergence>,
    acc: spherebot_sim::metrics::Accumulator,
    rows: Vec<Row>,
    every: u64,
    latest: Option<Telemetry>,
}

impl World {
    fn xi(&self, t: f64) -> [f64; 2] {
        let s = &self.scenario;
        disturbance::total(&s.eccentric_torque, &s.rolling_friction, &s.pulses, t)
    }

    /// The encoder's count from the plant (or the still pose).
    fn count(&self) -> i64 {
        let x = if self.origin.is_some() {
            &self.x
        } else {
            &self.still
        };
        ((joints(x)[0] + x[4]) * self.counts_per_rad).round() as i64
    }

    /// One RK4 step with the PWMs' outputs.
    fn step(&mut self, p: &Periph, step_cycles: u64) {
        let s = &self.scenario;
        let h = s.step;
        let t = self.k as f64 * h;
        let now = self.origin.unwrap() + self.k * step_cycles;
        // The servo takes the pulse at each frame's start.
        let servo_pwm = &p.pwm[0];
        let frame = servo_pwm.period_cycles().max(1);
        let index = now.saturating_sub(servo_pwm.started_at) / frame;
        if index != self.frame_index || self.horn.is_none() {
            self.frame_index = index;
            let hw = s.onboard.hardware.unwrap();
            self.horn = servo_pwm
                .pulse_us()
                .map(|us| (us - hw.servo.centre_pulse) / hw.servo.pulse_per_radian);
        }
        let [_, pitch_rate, beta, beta_rate] = joints(&self.x);
        let sign = if p.pin(0, 21) { -1.0 } else { 1.0 };
        let duty = sign * p.pwm[1].duty();
        let torque = [
            self.horn
                .map_or(0.0, |hz| self.servo.pendulum_torque(hz, beta, beta_rate)),
            self.motor.torque(duty, pitch_rate + self.x[5]),
        ];
        self.last_torque = torque;
        let d = self.xi(t);
        let terms = self.plant.terms(&self.x);
        let true_reference = [
            terms.balance.equilibrium_angle(d[0]).0,
            terms.velocity.equilibrium_angle(d[1]).0,
        ];
        let (estimate, reference, bits, setpoint) = match &self.latest {
            Some(f) => (
                f.estimate.map(f64::from),
                f.reference.map(f64::from),
                f.faults,
                [f64::from(f.setpoint.lean), f64::from(f.setpoint.velocity)],
            ),
            None => ([0.0; 2], [0.0; 2], 0, [0.0; 2]),
        };
        let row = Row {
            t,
            x: self.x,
            torque,
            disturbance: d,
            setpoint: [s.reference_lean.at(t), s.reference_velocity.at(t)],
            estimate,
            pendulum_reference: reference,
            true_reference,
            faults: Faults {
                asin_clamp: [bits & faults::ASIN_CLAMP != 0; 2],
                non_finite_input: bits & faults::CONTROLLER_HELD != 0,
                non_finite_output: false,
            },
            pose: None,
            guidance: None,
        };
        let _ = setpoint;
        self.acc.push(&row);
        if self.k.is_multiple_of(self.every) {
            self.rows.push(row);
        }
        let k1 = self.plant.derivative_from(&terms, &self.x, torque, d);
        let plant = &self.plant;
        let x = rk4_step_from(t, &self.x, h, k1, |t, x| {
            plant.derivative(
                x,
                torque,
                disturbance::total(&s.eccentric_torque, &s.rolling_friction, &s.pulses, t),
            )
        });
        self.x = x;
        self.k += 1;
        if let Some(cause) = bad_state(&self.x) {
            self.diverged = Some(Divergence { t: t + h, cause });
        }
    }

    /// The burst's words from the truth (the still pose before the loop closes).
    fn sample(&mut self) -> [i16; 7] {
        if self.origin.is_some() {
            let t = self.k as f64 * self.scenario.step;
            let d = self.xi(t);
            let xdot = self.plant.derivative(&self.x, self.last_torque, d);
            self.imu.read(&self.x, &xdot)
        } else {
            self.imu.read(&self.still, &[0.0; 8])
        }
    }
}

/// Runs `scenario` (the decoupled plant; `[hardware]` and `[estimation]`
/// required: the image runs the on-board chain) with the image at `elf`.
pub fn run(elf: &std::path::Path, scenario: &Scenario, script: &Script) -> Result<Run, String> {
    let image = Image::load(elf)?;
    let (Some(hw), Some(est)) = (scenario.onboard.hardware, scenario.onboard.estimation) else {
        return Err(
            "the image runs the on-board chain: the scenario needs [hardware] and [estimation]"
                .into(),
        );
    };
    let step_cycles = (scenario.step * CLOCK_HZ as f64).round() as u64;
    if step_cycles == 0 || (step_cycles as f64 / CLOCK_HZ as f64 - scenario.step).abs() > 1e-12 {
        return Err(format!(
            "step: {} s is not a whole number of 64 MHz cycles",
            scenario.step
        ));
    }
    let mut still = scenario.initial;
    for i in [1, 3, 5, 7] {
        still[i] = 0.0;
    }
    let mut w = World {
        scenario: scenario.clone(),
        plant: Plant::new(scenario.robot),
        x: scenario.initial,
        still,
        imu: Imu::new(est.imu, scenario.robot.gravity, scenario.robot.shell_radius),
        servo: Servo::new(&hw),
        motor: DcMotor::new(&hw),
        counts_per_rad: hw.motor.counts_per_revolution / std::f64::consts::TAU,
        horn: None,
        frame_index: 0,
        last_torque: [0.0; 2],
        k: 0,
        origin: None,
        diverged: None,
        acc: accumulator_for(scenario),
        rows: Vec::new(),
        every: (scenario.output_period / scenario.step).round().max(1.0) as u64,
        latest: None,
    };
    let total_steps = (scenario.duration / scenario.step).round() as u64;
    let mut uc = machine(&image)?;
    uc.get_data_mut().p.reset(false);
    uc.get_data_mut().p.encoder_count = w.count();
    // Paint RAM as the image would not (the bench reads the stack's depth
    // from the image's own painting; RAM starts zero here).
    let mut session = Session::new();
    let mut queue: VecDeque<Command> = VecDeque::new();
    queue.push_back(Command::Start);
    let mut sent_setpoint: Option<[f64; 2]> = None;
    let mut decoder = Decoder::<Telemetry, TELEMETRY_FRAME>::new();
    let mut tx_seen = 0usize;
    let mut telemetry = Vec::new();
    let mut awake = Vec::new();
    let mut awake_rise: Option<(u64, u64)> = None;
    let mut read_to_pwm = Vec::new();
    let mut last_burst: Option<u64> = None;
    let mut pwm_seen = 0usize;
    let mut resets = Vec::new();
    let mut led = false;
    let mut last_pc_ms = u64::MAX;
    let mut rx_free_at = 0u64;
    let mut hang_sent = false;
    let debug = std::env::var_os("SITL_NRF_DEBUG").is_some();
    loop {
        // Run the CPU until the next plant step (or the idle call, or a burst).
        let now = uc.get_data().p.now;
        let next_step = match w.origin {
            Some(o) => o + (w.k + 1) * step_cycles,
            None => (now / step_cycles + 1) * step_cycles,
        };
        uc.get_data_mut().stop_at = if std::env::var_os("SITL_NRF_BIG").is_some() {
            now + 6_400_000
        } else {
            next_step.max(now + 1)
        };
        let pc = uc.reg_read(RegisterARM::PC).map_err(|x| format!("{x:?}"))?;
        if let Err(x) = uc.emu_start(pc | 1, 0, 0, 0) {
            if debug {
                eprintln!(
                    "crash at {} cycles, {} resets, sp 0x{:08X}",
                    uc.get_data().p.now,
                    resets.len(),
                    uc.reg_read(RegisterARM::SP).unwrap_or(0)
                );
            }
            return Err(format!("the image crashed at pc 0x{pc:08X}: {x:?}"));
        }
        // A burst started: the MPU6050's words now.
        if std::mem::take(&mut uc.get_data_mut().p.burst_pending) {
            let words = w.sample();
            let at = uc.get_data().p.now;
            uc.get_data_mut().p.mpu.set_words(&words);
            last_burst = Some(at);
        }
        // Idle: skip to the next event or plant step.
        if std::mem::take(&mut uc.get_data_mut().idle_hit) {
            let c = uc.get_data_mut();
            c.resume_idle = true;
            let now = c.p.now;
            let to =
                c.p.next_event()
                    .map_or(next_step, |e| e.min(next_step))
                    .max(now);
            c.p.now = to;
        }
        {
            let c = uc.get_data_mut();
            c.p.settle();
        }
        let now = uc.get_data().p.now;
        // The watchdog.
        let p = &uc.get_data().p;
        if let Some(to) = p.wdt_timeout() {
            if now > p.wdt_reloaded + to {
                resets.push(now);
                uc.get_data_mut().p.reset(true);
                uc.get_data_mut().resume_idle = false;
                for (a, d) in &image.segments {
                    uc.mem_write(*a, d).map_err(|x| format!("{x:?}"))?;
                }
                reset_cpu(&mut uc)?;
                let _ = uc.reg_write(RegisterARM::PRIMASK, 0);
            }
        }
        // The probes: the run LED (P0.13) and awake (P1.08).
        let p = &uc.get_data().p;
        let instr = uc.get_data().instructions;
        let awake_now = p.pin(1, 8);
        match (awake_rise, awake_now) {
            (None, true) => awake_rise = Some((now, instr)),
            (Some((at, i0)), false) => {
                if w.origin.is_some() {
                    awake.push(Awake {
                        at,
                        instructions: instr - i0,
                    });
                }
                awake_rise = None;
            }
            _ => {}
        }
        let led_now = p.pin(0, 13);
        if led_now && !led && w.origin.is_none() {
            w.origin = Some(last_burst.unwrap_or(now));
        }
        led = led_now;
        // Read to PWM: the first PWM write after each burst.
        let writes = &uc.get_data().p.pwm_writes;
        if let (Some(b), true) = (last_burst, writes.len() > pwm_seen) {
            if let Some(&(c, _)) = writes[pwm_seen..].iter().find(|(c, _)| *c >= b) {
                if w.origin.is_some() && led {
                    read_to_pwm.push(c - b);
                }
                last_burst = None;
            }
        }
        pwm_seen = writes.len();
        // The plant.
        if let Some(o) = w.origin {
            while o + (w.k + 1) * step_cycles <= now && w.k < total_steps && w.diverged.is_none() {
                let p = std::mem::take(&mut uc.get_data_mut().p);
                w.step(&p, step_cycles);
                uc.get_data_mut().p = p;
            }
        }
        uc.get_data_mut().p.encoder_count = w.count();
        let plant_t = |c: u64| match w.origin {
            Some(o) => (c as f64 - o as f64) / CLOCK_HZ as f64,
            None => c as f64 / CLOCK_HZ as f64 - 1e9,
        };
        // Telemetry out.
        let p = &uc.get_data().p;
        for &(c, b) in &p.tx_bytes[tx_seen..] {
            decoder.push(b);
            while let Some(f) = decoder.next_message() {
                session.received(&f, c * 1000 / CLOCK_HZ);
                w.latest = Some(f);
                telemetry.push(Received {
                    t: plant_t(c),
                    frame: f,
                });
            }
        }
        tx_seen = p.tx_bytes.len();
        // The PC, every ms: the scenario's setpoint as it changes, the script.
        let ms = now * 1000 / CLOCK_HZ;
        if debug && (ms / 100 != last_pc_ms / 100 || std::env::var_os("SITL_NRF_TRACE").is_some()) {
            eprintln!(
                "t {ms} ms, {} instructions, pc 0x{:08X}, frames {}, latest {:?}",
                uc.get_data().instructions,
                uc.reg_read(RegisterARM::PC).unwrap_or(0),
                telemetry.len(),
                w.latest.map(|f| (f.mode, f.faults))
            );
        }
        if ms != last_pc_ms {
            last_pc_ms = ms;
            let t = if w.origin.is_some() {
                plant_t(now)
            } else {
                0.0
            };
            let sp = [
                scenario.reference_lean.at(t),
                scenario.reference_velocity.at(t),
            ];
            if sent_setpoint != Some(sp) {
                sent_setpoint = Some(sp);
                queue.push_back(Command::Setpoint(Setpoint {
                    lean: sp[0] as f32,
                    velocity: sp[1] as f32,
                }));
            }
            if let Some(h) = script.hang_at {
                if w.origin.is_some() && t >= h && !hang_sent {
                    hang_sent = true;
                    queue.push_back(Command::SetGain {
                        index: 255,
                        value: 0.0,
                    });
                }
            }
            let silent = script
                .silent_from
                .is_some_and(|s| w.origin.is_some() && t >= s);
            uc.get_data_mut().p.mpu.present = !script
                .nack
                .is_some_and(|(a, b)| w.origin.is_some() && t >= a && t < b);
            if !silent {
                match session.poll(ms, queue.front()) {
                    Poll::Send { command, queued } => {
                        if queued {
                            queue.pop_front();
                        }
                        let mut buf = [0u8; 32];
                        if let Ok(n) = command.encode(&mut buf) {
                            let p = &mut uc.get_data_mut().p;
                            let mut at = rx_free_at.max(now);
                            for &b in &buf[..n] {
                                at += UART_BYTE;
                                p.rx_line.push_back((at, b));
                            }
                            rx_free_at = at;
                        }
                    }
                    Poll::Refused(_) => {
                        queue.pop_front();
                    }
                    _ => {}
                }
            }
        }
        if w.k >= total_steps || w.diverged.is_some() {
            break;
        }
        if w.origin.is_none() && now as f64 / CLOCK_HZ as f64 > START_TIMEOUT {
            break;
        }
    }
    let cpu = uc.get_data();
    // The deepest stack: the lowest painted byte that changed.
    let from = image.heap_start;
    let top = RAM.0 + RAM.1;
    let ram = uc
        .mem_read_as_vec(from, (top - from) as usize)
        .map_err(|x| format!("{x:?}"))?;
    let untouched = ram.iter().take_while(|&&b| b == PAINT).count() as u64;
    let stack = top - from - untouched;
    let metrics = w.acc.finish(0, 0, w.diverged.as_ref());
    Ok(Run {
        identity: image.identity.clone(),
        metrics,
        rows: w.rows,
        telemetry,
        awake,
        read_to_pwm,
        flash: image.flash,
        static_ram: image.static_ram,
        stack,
        resets,
        unmodelled: cpu.p.unmodelled.clone(),
        link_errors: u64::from(cpu.p.rx_lost)
            + u64::from(decoder.stats().crc_errors)
            + u64::from(decoder.stats().dropped_bytes),
        instructions: cpu.instructions,
        started: w.origin.is_some(),
    })
}
