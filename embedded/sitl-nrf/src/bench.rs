//! The lockstep: the image on unicorn's Cortex-M4 with [`crate::nrf`]'s
//! peripherals, in the controller's place in the host runner's loop
//! (spherebot_sim::run::simulate_image: its plant, decoupled or 3D by the
//! scenario's `[plant] kind`, Ξ(t), setpoints, rows, metrics and
//! divergence), on one 64 MHz clock.
//!
//! Time. Every instruction executed is one cycle (a CPI-1 model of the
//! Cortex-M4F; the real core takes more for loads, branches and
//! FP divides, so awake times here are a lower bound: see
//! docs/FIRMWARE.md). When the loop calls `spherebot_idle` the bench skips
//! the clock to the next peripheral event. The runner asks for the image's
//! clock to reach the end of each integration step; the outputs the PWMs
//! hold then drive the plant over that step.
//!
//! The chain: the MPU6050's words from the plant's truth (the box's
//! specific force and rates, spherebot_sim::run::Probe) through
//! spherebot-sim's IMU model (`[estimation.imu]`), sampled when the burst
//! starts; the encoder on the motor's α at its counts; the servo's horn
//! from PWM0's pulse, taken at each 20 ms frame's start, and the motor's
//! duty from PWM1 and the direction pin, through the runner's servo and
//! DC-motor models. Before the loop first closes (the run LED, P0.13,
//! rising) the robot is held still at its initial pose, as `simulate`
//! calibrates before t = 0; the plant's t = 0 is that period's burst.
//!
//! The PC is spherebot-link's [`Session`]: Start and the scenario's
//! setpoints, heartbeats, over UARTE0's RX line at 115 200 Bd.

use crate::elf::Image;
use crate::nrf::{self, Periph, CLOCK_HZ, UART_BYTE};
use spherebot_link::{
    Boot, Calibration, Command, Decoder, Message, Poll, Session, Setpoint, Telemetry, Uplink,
    UPLINK_FRAME_MAX,
};
use spherebot_sim::imu::Imu;
use spherebot_sim::log::Row;
use spherebot_sim::metrics::Metrics;
use spherebot_sim::run::{Columns, Drive, Image as ImageInLoop, Probe};
use spherebot_sim::runner::run_image_scenario;
use spherebot_sim::scenario::Scenario;
use spherebot_sim::sink::KeptRows;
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
    /// Plant times, s, over which the MPU6050's data registers keep the
    /// last burst's words (a frozen sensor).
    pub freeze: Option<(f64, f64)>,
    /// Plant time, s, from which the PC stops sending (the link is lost).
    pub silent_from: Option<f64>,
    /// Plant time, s, at which SetGain 255 is sent (a test-hang image hangs).
    pub hang_at: Option<f64>,
    /// Plant time, s, at which SetGain 254 is sent (a test-hang image panics).
    pub panic_at: Option<f64>,
}

/// The servo's neutral pulse, µs (the image's spherebot_app::NEUTRAL,
/// 3 000 half-µs): with the motor at zero duty, the outputs are safe.
pub const NEUTRAL_US: f64 = 1500.0;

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
    /// Every boot frame (after each reset, then once a second), with its
    /// plant time; each says what the ELF's identity line says (checked).
    pub boots: Vec<(f64, Boot)>,
    /// Every calibration report (once after each reset), with its plant time.
    pub calibrations: Vec<(f64, Calibration)>,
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
    /// Plant time and whether the outputs were safe (the motor at zero
    /// duty, the servo at neutral or limp) at each change of that.
    pub safe_changes: Vec<(f64, bool)>,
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
    /// The IT instruction and the end of its block, the one being
    /// executed (a stop inside one would lose its condition state on
    /// resuming); (0, 0) outside one.
    it_block: (u64, u64),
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
        it_block: (0, 0),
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
                    c.it_block = (addr, u64::from(end));
                    return;
                }
            }
            // Inside the block: after its IT and before its end (a stale
            // block's end must not hold off a stop at a lower address, such
            // as the panic handler's loop).
            if addr > c.it_block.0 && addr < c.it_block.1 {
                return;
            }
            c.it_block = (0, 0);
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

/// The image on the emulated board, as the run loop's [`ImageInLoop`]: the
/// CPU and its peripherals, the PC's session and what the bench records.
struct Board<'a> {
    uc: Unicorn<'a, Cpu>,
    image: Image,
    script: Script,
    /// The scenario's setpoint schedules, sent over the link as they change.
    reference: [spherebot_sim::disturbance::Schedule; 2],
    hardware: spherebot_core::hardware::HardwareParams<f64>,
    imu: Imu,
    counts_per_rad: f64,
    step_cycles: u64,
    /// The servo horn of the current 20 ms frame; None when no pulse.
    horn: Option<f64>,
    frame_index: u64,
    /// The cycle of the plant's t = 0 (the closing period's burst).
    origin: Option<u64>,
    latest: Option<Telemetry>,
    session: Session,
    queue: VecDeque<Command>,
    sent_setpoint: Option<[f64; 2]>,
    decoder: Decoder<Uplink, UPLINK_FRAME_MAX>,
    tx_seen: usize,
    telemetry: Vec<Received>,
    boots: Vec<(f64, Boot)>,
    calibrations: Vec<(f64, Calibration)>,
    awake: Vec<Awake>,
    awake_rise: Option<(u64, u64)>,
    read_to_pwm: Vec<u64>,
    last_burst: Option<u64>,
    pwm_seen: usize,
    resets: Vec<u64>,
    led: bool,
    last_pc_ms: u64,
    rx_free_at: u64,
    hang_sent: bool,
    panic_sent: bool,
    /// The MPU6050's words are held (Script::freeze).
    frozen: bool,
    safe: Option<bool>,
    safe_changes: Vec<(f64, bool)>,
    debug: bool,
}

impl Board<'_> {
    /// Plant time at cycle `c`, s (far negative before the loop closed).
    fn plant_t(&self, c: u64) -> f64 {
        match self.origin {
            Some(o) => (c as f64 - o as f64) / CLOCK_HZ as f64,
            None => c as f64 / CLOCK_HZ as f64 - 1e9,
        }
    }

    /// One slice of the CPU up to cycle `stop` (or the idle call, or a
    /// burst), then the peripherals, the probes, the telemetry and the PC.
    fn slice(&mut self, stop: u64, probe: &mut dyn Probe) -> Result<(), String> {
        let now = self.uc.get_data().p.now;
        self.uc.get_data_mut().stop_at = stop.max(now + 1);
        let pc = self
            .uc
            .reg_read(RegisterARM::PC)
            .map_err(|x| format!("{x:?}"))?;
        if let Err(x) = self.uc.emu_start(pc | 1, 0, 0, 0) {
            return Err(format!("the image crashed at pc 0x{pc:08X}: {x:?}"));
        }
        // A burst started: the MPU6050's words from the plant's truth now
        // (unless the sensor is frozen: the last words again).
        if std::mem::take(&mut self.uc.get_data_mut().p.burst_pending) && !self.frozen {
            let s = probe.signals();
            let words = self.imu.read_ideal(s.specific_force, s.gyro);
            let at = self.uc.get_data().p.now;
            self.uc.get_data_mut().p.mpu.set_words(&words);
            self.last_burst = Some(at);
        }
        // Idle: skip to the next event or the slice's end.
        if std::mem::take(&mut self.uc.get_data_mut().idle_hit) {
            let c = self.uc.get_data_mut();
            c.resume_idle = true;
            let now = c.p.now;
            c.p.now = c.p.next_event().map_or(stop, |e| e.min(stop)).max(now);
        }
        self.uc.get_data_mut().p.settle();
        let now = self.uc.get_data().p.now;
        // The watchdog.
        let p = &self.uc.get_data().p;
        if let Some(to) = p.wdt_timeout() {
            if now > p.wdt_reloaded + to {
                self.resets.push(now);
                self.uc.get_data_mut().p.reset(true);
                self.uc.get_data_mut().resume_idle = false;
                for (a, d) in &self.image.segments {
                    self.uc.mem_write(*a, d).map_err(|x| format!("{x:?}"))?;
                }
                reset_cpu(&mut self.uc)?;
                let _ = self.uc.reg_write(RegisterARM::PRIMASK, 0);
            }
        }
        // The probes: the run LED (P0.13) and awake (P1.08).
        let p = &self.uc.get_data().p;
        let instr = self.uc.get_data().instructions;
        match (self.awake_rise, p.pin(1, 8)) {
            (None, true) => self.awake_rise = Some((now, instr)),
            (Some((at, i0)), false) => {
                if self.origin.is_some() {
                    self.awake.push(Awake {
                        at,
                        instructions: instr - i0,
                    });
                }
                self.awake_rise = None;
            }
            _ => {}
        }
        let led_now = p.pin(0, 13);
        if led_now && !self.led && self.origin.is_none() {
            self.origin = Some(self.last_burst.unwrap_or(now));
        }
        self.led = led_now;
        // Read to PWM: the first PWM write after each burst.
        let writes = &self.uc.get_data().p.pwm_writes;
        if let (Some(b), true) = (self.last_burst, writes.len() > self.pwm_seen) {
            if let Some(&(c, _)) = writes[self.pwm_seen..].iter().find(|(c, _)| *c >= b) {
                if self.origin.is_some() && self.led {
                    self.read_to_pwm.push(c - b);
                }
                self.last_burst = None;
            }
        }
        self.pwm_seen = writes.len();
        // The encoder on the motor's angle α.
        let count = (probe.joints().motor * self.counts_per_rad).round() as i64;
        self.uc.get_data_mut().p.encoder_count = count;
        // Telemetry out.
        let n = self.uc.get_data().p.tx_bytes.len();
        for i in self.tx_seen..n {
            let (c, b) = self.uc.get_data().p.tx_bytes[i];
            self.decoder.push(b);
            while let Some(m) = self.decoder.next_message() {
                match m {
                    Uplink::Telemetry(f) => {
                        self.session.received(&f, c * 1000 / CLOCK_HZ);
                        self.latest = Some(f);
                        self.telemetry.push(Received {
                            t: self.plant_t(c),
                            frame: f,
                        });
                    }
                    Uplink::Boot(b) => self.boots.push((self.plant_t(c), b)),
                    Uplink::Calibration(k) => self.calibrations.push((self.plant_t(c), k)),
                }
            }
        }
        self.tx_seen = n;
        self.pc(now);
        Ok(())
    }

    /// The PC, every ms: the scenario's setpoint as it changes, the script.
    fn pc(&mut self, now: u64) {
        let ms = now * 1000 / CLOCK_HZ;
        if self.debug && ms / 100 != self.last_pc_ms / 100 {
            eprintln!(
                "t {ms} ms, {} instructions, pc 0x{:08X}, frames {}, latest {:?}",
                self.uc.get_data().instructions,
                self.uc.reg_read(RegisterARM::PC).unwrap_or(0),
                self.telemetry.len(),
                self.latest.map(|f| (f.mode, f.faults))
            );
        }
        if ms == self.last_pc_ms {
            return;
        }
        self.last_pc_ms = ms;
        let started = self.origin.is_some();
        let t = if started { self.plant_t(now) } else { 0.0 };
        let sp = [self.reference[0].at(t), self.reference[1].at(t)];
        if self.sent_setpoint != Some(sp) {
            self.sent_setpoint = Some(sp);
            self.queue.push_back(Command::Setpoint(Setpoint {
                lean: sp[0] as f32,
                velocity: sp[1] as f32,
            }));
        }
        for (at, index) in [(self.script.hang_at, 255), (self.script.panic_at, 254)] {
            if let Some(at) = at {
                let sent = if index == 255 {
                    &mut self.hang_sent
                } else {
                    &mut self.panic_sent
                };
                if started && t >= at && !*sent {
                    *sent = true;
                    self.queue.push_back(Command::SetGain { index, value: 0.0 });
                }
            }
        }
        let silent = self.script.silent_from.is_some_and(|s| started && t >= s);
        self.frozen = self
            .script
            .freeze
            .is_some_and(|(a, b)| started && t >= a && t < b);
        self.uc.get_data_mut().p.mpu.present = !self
            .script
            .nack
            .is_some_and(|(a, b)| started && t >= a && t < b);
        if silent {
            return;
        }
        match self.session.poll(ms, self.queue.front()) {
            Poll::Send { command, queued } => {
                if queued {
                    self.queue.pop_front();
                }
                let mut buf = [0u8; 32];
                if let Ok(n) = command.encode(&mut buf) {
                    let p = &mut self.uc.get_data_mut().p;
                    let mut at = self.rx_free_at.max(now);
                    for &b in &buf[..n] {
                        at += UART_BYTE;
                        p.rx_line.push_back((at, b));
                    }
                    self.rx_free_at = at;
                }
            }
            Poll::Refused(_) => {
                self.queue.pop_front();
            }
            _ => {}
        }
    }
}

impl ImageInLoop for Board<'_> {
    fn switch_on(&mut self, probe: &mut dyn Probe) -> Result<(), String> {
        while self.origin.is_none() {
            let now = self.uc.get_data().p.now;
            if now as f64 / CLOCK_HZ as f64 > START_TIMEOUT {
                let last = self.latest;
                return Err(format!(
                    "the image did not close the loop within {START_TIMEOUT} s of power-on (frames: {}, last mode {:?}, faults: {})",
                    self.telemetry.len(),
                    last.map(|f| f.mode),
                    last.map_or("none".into(), |f| {
                        let names: Vec<_> = spherebot_link::fault_names(f.faults).collect();
                        if names.is_empty() { "none".to_string() } else { names.join(", ") }
                    })
                ));
            }
            self.slice((now / self.step_cycles + 1) * self.step_cycles, probe)?;
        }
        Ok(())
    }

    fn run_to(&mut self, t: f64, probe: &mut dyn Probe) -> Result<Drive, String> {
        let origin = self.origin.expect("switched on");
        let until = origin + (t * CLOCK_HZ as f64).round() as u64;
        // The encoder on the motor's angle α at the step's start.
        self.uc.get_data_mut().p.encoder_count =
            (probe.joints().motor * self.counts_per_rad).round() as i64;
        while self.uc.get_data().p.now < until {
            self.slice(until, probe)?;
        }
        // The servo takes the pulse at each frame's start (the step's start).
        let p = &self.uc.get_data().p;
        let at = origin + (probe.t() * CLOCK_HZ as f64).round() as u64;
        let servo_pwm = &p.pwm[0];
        let frame = servo_pwm.period_cycles().max(1);
        let index = at.saturating_sub(servo_pwm.started_at) / frame;
        if index != self.frame_index || self.horn.is_none() {
            self.frame_index = index;
            let s = &self.hardware.servo;
            self.horn = servo_pwm
                .pulse_us()
                .map(|us| (us - s.centre_pulse) / s.pulse_per_radian);
        }
        let sign = if p.pin(0, 21) { -1.0 } else { 1.0 };
        let duty = sign * p.pwm[1].duty();
        let safe = duty == 0.0 && servo_pwm.pulse_us().is_none_or(|us| us == NEUTRAL_US);
        if self.safe != Some(safe) {
            self.safe = Some(safe);
            self.safe_changes.push((probe.t(), safe));
        }
        Ok(Drive::Actuators {
            horn: self.horn,
            duty,
        })
    }

    fn columns(&self) -> Option<Columns> {
        self.latest.as_ref().map(Columns::of_telemetry)
    }
}

/// Runs `scenario` on its plant (`[plant] kind`, decoupled or 3D; the
/// host runner's, spherebot_sim::run::simulate_image) with the image at
/// `elf` in the controller's place; `[hardware]` and `[estimation]`
/// required: the image runs the on-board chain.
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
    let mut uc = machine(&image)?;
    uc.get_data_mut().p.reset(false);
    let mut queue = VecDeque::new();
    queue.push_back(Command::Start);
    let mut board = Board {
        uc,
        script: script.clone(),
        reference: [
            scenario.reference_lean.clone(),
            scenario.reference_velocity.clone(),
        ],
        hardware: hw,
        imu: Imu::new(est.imu, scenario.robot.gravity, scenario.robot.shell_radius),
        counts_per_rad: hw.motor.counts_per_revolution / std::f64::consts::TAU,
        step_cycles,
        horn: None,
        frame_index: 0,
        origin: None,
        latest: None,
        session: Session::new(),
        queue,
        sent_setpoint: None,
        decoder: Decoder::new(),
        tx_seen: 0,
        telemetry: Vec::new(),
        boots: Vec::new(),
        calibrations: Vec::new(),
        awake: Vec::new(),
        awake_rise: None,
        read_to_pwm: Vec::new(),
        last_burst: None,
        pwm_seen: 0,
        resets: Vec::new(),
        led: false,
        last_pc_ms: u64::MAX,
        rx_free_at: 0,
        hang_sent: false,
        panic_sent: false,
        frozen: false,
        safe: None,
        safe_changes: Vec::new(),
        debug: std::env::var_os("SITL_NRF_DEBUG").is_some(),
        image,
    };
    let mut rows = KeptRows::all();
    let result = run_image_scenario(scenario, &mut board, &mut rows).map_err(|e| e.to_string())?;
    // The deepest stack: the lowest painted byte that changed.
    let from = board.image.heap_start;
    let top = RAM.0 + RAM.1;
    let ram = board
        .uc
        .mem_read_as_vec(from, (top - from) as usize)
        .map_err(|x| format!("{x:?}"))?;
    let untouched = ram.iter().take_while(|&&b| b == PAINT).count() as u64;
    let stack = top - from - untouched;
    // What the image says it is over the link is what its ELF says.
    if let Some((_, b)) = board
        .boots
        .iter()
        .find(|(_, b)| b.to_string() != board.image.identity)
    {
        return Err(format!(
            "the image's boot frame says {b:?} ({b}), its ELF's identity says {:?}",
            board.image.identity
        ));
    }
    let cpu = board.uc.get_data();
    Ok(Run {
        identity: board.image.identity.clone(),
        metrics: result.metrics,
        rows: rows.into_rows(),
        telemetry: board.telemetry,
        boots: board.boots,
        calibrations: board.calibrations,
        awake: board.awake,
        read_to_pwm: board.read_to_pwm,
        flash: board.image.flash,
        static_ram: board.image.static_ram,
        stack,
        resets: board.resets,
        unmodelled: cpu.p.unmodelled.clone(),
        link_errors: u64::from(cpu.p.rx_lost)
            + u64::from(board.decoder.stats().crc_errors)
            + u64::from(board.decoder.stats().dropped_bytes)
            + u64::from(board.decoder.stats().malformed),
        instructions: cpu.instructions,
        started: board.origin.is_some(),
        safe_changes: board.safe_changes,
    })
}
