//! The nRF52840's peripherals that the Nano 33 BLE image touches, at the
//! register level (nRF52840 Product Specification v1.7), on a 64 MHz
//! cycle clock: CLOCK/POWER, UARTE0 (EasyDMA both ways), TWIM0 (EasyDMA;
//! an MPU6050 at 0x68 on the bus), TIMER0/TIMER1 (timer and counter
//! modes, CAPTURE/COMPARE), PPI (event → task), QDEC (the accumulator),
//! PWM0/PWM1 (sequence 0, one common value), WDT, GPIO P0/P1. Any other
//! peripheral address the image reads or writes is counted
//! ([`Periph::unmodelled`]) so that a test can refuse an image that
//! touches what is not modelled.
//!
//! Timed behaviour: a UART byte takes 10 bits at 115 200 Bd; an I²C
//! transfer 9 bits per byte at 400 kHz plus start and stop; an event
//! becomes visible when the clock passes its time.

use std::collections::VecDeque;

/// The CPU clock, Hz.
pub const CLOCK_HZ: u64 = 64_000_000;
/// One UART byte (start, 8 data, stop at 115 200 Bd), cycles.
pub const UART_BYTE: u64 = CLOCK_HZ * 10 / 115_200;
/// One I²C byte with its acknowledge at 400 kHz, cycles.
pub const I2C_BYTE: u64 = CLOCK_HZ * 9 / 400_000;

/// Peripheral base addresses.
pub mod base {
    /// CLOCK and POWER share one block.
    pub const CLOCK: u64 = 0x4000_0000;
    /// UARTE0.
    pub const UARTE0: u64 = 0x4000_2000;
    /// TWIM0.
    pub const TWIM0: u64 = 0x4000_3000;
    /// TIMER0.
    pub const TIMER0: u64 = 0x4000_8000;
    /// TIMER1.
    pub const TIMER1: u64 = 0x4000_9000;
    /// WDT.
    pub const WDT: u64 = 0x4001_0000;
    /// QDEC.
    pub const QDEC: u64 = 0x4001_2000;
    /// PWM0.
    pub const PWM0: u64 = 0x4001_C000;
    /// PPI.
    pub const PPI: u64 = 0x4001_F000;
    /// PWM1.
    pub const PWM1: u64 = 0x4002_1000;
    /// GPIO P0 (P1 at +0x300).
    pub const P0: u64 = 0x5000_0000;
}

/// The MPU6050 on the bus: its 128 registers, the burst's words set by
/// the bench before each read.
#[derive(Clone, Debug)]
pub struct Mpu6050 {
    /// The register file.
    pub regs: [u8; 128],
    /// Answers its address (false: every transfer is not acknowledged).
    pub present: bool,
    /// Register writes seen.
    pub writes: u32,
    /// Bursts from ACCEL_XOUT_H read.
    pub bursts: u32,
}

impl Default for Mpu6050 {
    fn default() -> Self {
        let mut regs = [0u8; 128];
        regs[0x75] = 0x68; // WHO_AM_I
        regs[0x6B] = 0x40; // PWR_MGMT_1 at reset: asleep
        Self {
            regs,
            present: true,
            writes: 0,
            bursts: 0,
        }
    }
}

impl Mpu6050 {
    /// The 14 data registers from the seven words (big-endian).
    pub fn set_words(&mut self, words: &[i16; 7]) {
        for (i, w) in words.iter().enumerate() {
            self.regs[0x3B + 2 * i..0x3B + 2 * i + 2].copy_from_slice(&w.to_be_bytes());
        }
    }
}

/// A 32-bit TIMER.
#[derive(Clone, Debug, Default)]
pub struct Timer {
    running: bool,
    counter_mode: bool,
    prescaler: u32,
    /// Value at `since` (timer mode) or the count (counter mode).
    value: u32,
    since: u64,
    cc: [u32; 6],
    events: [bool; 6],
    /// The value at the last compare check.
    checked: u32,
}

impl Timer {
    /// Cycles per tick at 64 MHz (16 MHz / 2^prescaler).
    fn cycles_per_tick(&self) -> u64 {
        4u64 << self.prescaler.min(9)
    }
    /// The counter at `now`.
    pub fn value(&self, now: u64) -> u32 {
        if self.running && !self.counter_mode {
            self.value
                .wrapping_add(((now - self.since) / self.cycles_per_tick()) as u32)
        } else {
            self.value
        }
    }
    /// COMPARE events for every CC the counter reached since the last check.
    fn check(&mut self, now: u64) {
        let v = self.value(now);
        let moved = v.wrapping_sub(self.checked);
        for i in 0..6 {
            if moved != 0 && self.cc[i].wrapping_sub(self.checked).wrapping_sub(1) < moved {
                self.events[i] = true;
            }
        }
        self.checked = v;
    }
    /// When COMPARE[`i`] fires next, cycles (timer mode, running).
    fn next_compare(&self, now: u64, i: usize) -> Option<u64> {
        if !self.running || self.counter_mode {
            return None;
        }
        let v = self.value(now);
        let ticks = u64::from(self.cc[i].wrapping_sub(v));
        let ticks = if ticks == 0 { 1 << 32 } else { ticks };
        // The tick boundary at which the counter reaches cc.
        let into = (now - self.since) % self.cycles_per_tick();
        Some(now - into + ticks * self.cycles_per_tick())
    }
    fn sync(&mut self, now: u64) {
        self.value = self.value(now);
        self.since = now;
    }
    fn read(&mut self, now: u64, off: u64) -> u32 {
        self.check(now);
        match off {
            0x140..=0x154 => u32::from(self.events[((off - 0x140) / 4) as usize]),
            0x504 => u32::from(self.counter_mode),
            0x508 => 3,
            0x510 => self.prescaler,
            0x540..=0x554 => self.cc[((off - 0x540) / 4) as usize],
            _ => 0,
        }
    }
    fn write(&mut self, now: u64, off: u64, v: u32) {
        self.check(now);
        match off {
            0x000 if v != 0 => {
                self.sync(now);
                self.running = true;
            }
            0x004 if v != 0 => {
                self.sync(now);
                self.running = false;
            }
            0x008 if v != 0 && self.running && self.counter_mode => {
                self.value = self.value.wrapping_add(1);
            }
            0x00C if v != 0 => {
                self.value = 0;
                self.since = now;
                self.checked = 0;
            }
            0x040..=0x054 if v != 0 => {
                self.cc[((off - 0x040) / 4) as usize] = self.value(now);
            }
            0x140..=0x154 => self.events[((off - 0x140) / 4) as usize] = v != 0,
            0x504 => {
                self.sync(now);
                self.counter_mode = v & 3 != 0;
            }
            0x510 => {
                self.sync(now);
                self.prescaler = v & 0xF;
            }
            0x540..=0x554 => {
                self.cc[((off - 0x540) / 4) as usize] = v;
                self.checked = self.value(now);
            }
            _ => {}
        }
    }
}

/// A PWM instance: sequence 0 with one common compare value.
#[derive(Clone, Debug, Default)]
pub struct Pwm {
    enabled: bool,
    prescaler: u32,
    top: u32,
    seq_ptr: u32,
    /// The compare value latched at the last SEQSTART (bit 15: polarity).
    pub latched: Option<u16>,
    /// The cycle at which the counter started (frames from there).
    pub started_at: u64,
    /// SEQSTART writes (one per output change).
    pub starts: u64,
}

impl Pwm {
    /// One PWM period, cycles.
    pub fn period_cycles(&self) -> u64 {
        (4u64 << self.prescaler.min(7)) * u64::from(self.top.max(1))
    }
    /// The high time of the latched value, as a fraction of the period
    /// (bit 15 set: high from the period's start until the compare).
    pub fn duty(&self) -> f64 {
        match self.latched {
            Some(v) if self.enabled => {
                let c = f64::from(v & 0x7FFF).min(f64::from(self.top));
                let high = if v & 0x8000 != 0 {
                    c
                } else {
                    f64::from(self.top) - c
                };
                high / f64::from(self.top.max(1))
            }
            _ => 0.0,
        }
    }
    /// The pulse width of the latched value, µs.
    pub fn pulse_us(&self) -> Option<f64> {
        self.latched
            .filter(|_| self.enabled)
            .map(|_| self.duty() * self.period_cycles() as f64 / (CLOCK_HZ as f64 / 1e6))
    }
}

/// Where an I²C transfer is.
#[derive(Clone, Debug, Default)]
struct Twim {
    enabled: bool,
    address: u8,
    shorts: u32,
    rx_ptr: u32,
    rx_max: u32,
    rx_amount: u32,
    tx_ptr: u32,
    tx_max: u32,
    tx_amount: u32,
    errorsrc: u32,
    ev_stopped: bool,
    ev_error: bool,
    ev_lasttx: bool,
    ev_lastrx: bool,
    ev_suspended: bool,
    /// A transfer in flight: the cycle its events appear.
    done_at: Option<u64>,
    /// Its outcome: (acknowledged).
    pending_ack: bool,
}

/// UARTE0.
#[derive(Clone, Debug, Default)]
struct Uarte {
    enabled: bool,
    shorts: u32,
    rx_ptr: u32,
    rx_max: u32,
    rx_latched_ptr: u32,
    rx_latched_max: u32,
    rx_pos: u32,
    rx_on: bool,
    tx_ptr: u32,
    tx_max: u32,
    tx_amount: u32,
    ev_rxdrdy: bool,
    ev_endrx: bool,
    ev_endtx: bool,
    ev_txstarted: bool,
    ev_rxstarted: bool,
    /// Bytes being sent, and when the next leaves.
    tx_queue: VecDeque<u8>,
    tx_next_at: u64,
}

/// Everything on the chip's buses besides the CPU and the memories.
#[derive(Clone, Debug, Default)]
pub struct Periph {
    /// The clock, cycles at 64 MHz since power-on (monotonic across resets).
    pub now: u64,
    /// RESETREAS.
    pub resetreas: u32,
    hfclk_started: bool,
    lfclk_started: bool,
    uarte: Uarte,
    twim: Twim,
    /// TIMER0, TIMER1.
    pub timers: [Timer; 2],
    ppi_en: u32,
    ppi_eep: [u32; 20],
    ppi_tep: [u32; 20],
    qdec_enabled: bool,
    qdec_started: bool,
    qdec_acc: i32,
    qdec_accread: i32,
    /// The encoder's count as the bench's plant sets it.
    pub encoder_count: i64,
    qdec_taken: i64,
    /// PWM0 (servo), PWM1 (motor).
    pub pwm: [Pwm; 2],
    wdt_started: bool,
    wdt_crv: u32,
    wdt_rren: u32,
    /// The last reload of the watchdog (or its start), cycles.
    pub wdt_reloaded: u64,
    /// GPIO OUT of P0 and P1.
    pub out: [u32; 2],
    /// The MPU6050.
    pub mpu: Mpu6050,
    /// Bytes the image sent on the UART, with the cycle each finished.
    pub tx_bytes: Vec<(u64, u8)>,
    /// Bytes waiting to arrive on the UART's RX line, with the cycle each
    /// completes.
    pub rx_line: VecDeque<(u64, u8)>,
    /// Bytes that arrived while the receiver was off (lost).
    pub rx_lost: u32,
    /// Burst reads from 0x3B started (cycle), for the bench to sample the IMU.
    pub burst_started: Vec<u64>,
    /// PWM SEQSTARTs (cycle, instance).
    pub pwm_writes: Vec<(u64, usize)>,
    /// Distinct peripheral addresses touched that are not modelled.
    pub unmodelled: Vec<u64>,
    /// Bytes EasyDMA wrote (address, byte), for the bench to put in RAM.
    pub dma_out: Vec<(u64, u8)>,
    /// The MPU6050's register pointer.
    twim_pointer: u8,
    /// A burst read started: the bench must sample the IMU now.
    pub burst_pending: bool,
}

/// A 32-bit register's value as bytes read at `addr` with `size`.
fn narrow(v: u32, addr: u64, size: usize) -> u64 {
    let shift = (addr & 3) * 8;
    let mask = if size >= 4 {
        u64::from(u32::MAX)
    } else {
        (1u64 << (8 * size)) - 1
    };
    (u64::from(v) >> shift) & mask
}

impl Periph {
    /// At power-on or after a reset (`by_watchdog`: RESETREAS.DOG); the
    /// clock, the plant's encoder and the MPU6050 carry on.
    pub fn reset(&mut self, by_watchdog: bool) {
        let keep = (
            self.now,
            std::mem::take(&mut self.mpu),
            self.encoder_count,
            std::mem::take(&mut self.tx_bytes),
            std::mem::take(&mut self.rx_line),
            std::mem::take(&mut self.burst_started),
            std::mem::take(&mut self.pwm_writes),
            std::mem::take(&mut self.unmodelled),
            self.rx_lost,
        );
        *self = Periph::default();
        self.now = keep.0;
        self.mpu = keep.1;
        self.encoder_count = keep.2;
        self.qdec_taken = keep.2;
        self.tx_bytes = keep.3;
        self.rx_line = keep.4;
        self.burst_started = keep.5;
        self.pwm_writes = keep.6;
        self.unmodelled = keep.7;
        self.rx_lost = keep.8;
        // The MPU6050 keeps its registers (its own supply).
        self.resetreas = if by_watchdog { 1 << 1 } else { 1 };
    }

    /// The watchdog's timeout, cycles (CRV + 1 LFCLK ticks).
    pub fn wdt_timeout(&self) -> Option<u64> {
        self.wdt_started
            .then(|| (u64::from(self.wdt_crv) + 1) * CLOCK_HZ / 32_768)
    }

    /// GPIO level of (port, pin).
    pub fn pin(&self, port: usize, pin: u32) -> bool {
        self.out[port] >> pin & 1 != 0
    }

    /// The earliest cycle after `self.now` at which something happens on
    /// its own (a byte sent or received, an I²C transfer ending, TIMER0's
    /// compare 0, the watchdog's timeout).
    pub fn next_event(&self) -> Option<u64> {
        let mut t: Option<u64> = None;
        let mut at = |c: u64| t = Some(t.map_or(c, |x| x.min(c)));
        if let Some(c) = self.twim.done_at {
            at(c);
        }
        if !self.uarte.tx_queue.is_empty() {
            at(self.uarte.tx_next_at);
        }
        if let Some(&(c, _)) = self.rx_line.front() {
            at(c);
        }
        for i in 0..2 {
            if let Some(c) = self.timers[0].next_compare(self.now, i) {
                at(c);
            }
        }
        if let Some(to) = self.wdt_timeout() {
            at(self.wdt_reloaded + to + 1);
        }
        t
    }

    /// Everything due up to `self.now`.
    pub fn settle(&mut self) {
        let now = self.now;
        if let Some(c) = self.twim.done_at {
            if now >= c {
                self.twim.done_at = None;
                self.finish_twim();
            }
        }
        while !self.uarte.tx_queue.is_empty() && now >= self.uarte.tx_next_at {
            let b = self.uarte.tx_queue.pop_front().unwrap();
            self.tx_bytes.push((self.uarte.tx_next_at, b));
            if self.uarte.tx_queue.is_empty() {
                self.uarte.ev_endtx = true;
            } else {
                self.uarte.tx_next_at += UART_BYTE;
            }
        }
        while self.rx_line.front().is_some_and(|&(c, _)| now >= c) {
            let (_, b) = self.rx_line.pop_front().unwrap();
            self.receive(b);
        }
        for t in &mut self.timers {
            t.check(now);
        }
    }

    /// The bench reads the registers of a peripheral (its memory-mapped read).
    pub fn read(&mut self, mem: &[u8], addr: u64, size: usize) -> u64 {
        self.settle();
        let _ = mem;
        let reg = addr & !3;
        let v = self.read32(reg);
        narrow(v, addr, size)
    }

    fn read32(&mut self, a: u64) -> u32 {
        let now = self.now;
        let off = a & 0xFFF;
        match a & !0xFFF {
            base::CLOCK => match off {
                0x100 => u32::from(self.hfclk_started),
                0x104 => u32::from(self.lfclk_started),
                0x40C => u32::from(self.hfclk_started) << 16 | u32::from(self.hfclk_started),
                0x418 => u32::from(self.lfclk_started) << 16,
                0x400 => self.resetreas,
                _ => 0,
            },
            base::UARTE0 => {
                let u = &self.uarte;
                match off {
                    0x108 => u32::from(u.ev_rxdrdy),
                    0x110 => u32::from(u.ev_endrx),
                    0x120 => u32::from(u.ev_endtx),
                    0x14C => u32::from(u.ev_rxstarted),
                    0x150 => u32::from(u.ev_txstarted),
                    0x200 => u.shorts,
                    0x500 if u.enabled => 8,
                    0x534 => u.rx_ptr,
                    0x538 => u.rx_max,
                    0x53C => u.rx_pos,
                    0x544 => u.tx_ptr,
                    0x548 => u.tx_max,
                    0x54C => u.tx_amount,
                    _ => 0,
                }
            }
            base::TWIM0 => {
                let t = &self.twim;
                match off {
                    0x104 => u32::from(t.ev_stopped),
                    0x124 => u32::from(t.ev_error),
                    0x148 => u32::from(t.ev_suspended),
                    0x15C => u32::from(t.ev_lastrx),
                    0x160 => u32::from(t.ev_lasttx),
                    0x200 => t.shorts,
                    0x4C4 => t.errorsrc,
                    0x500 if t.enabled => 6,
                    0x534 => t.rx_ptr,
                    0x538 => t.rx_max,
                    0x53C => t.rx_amount,
                    0x544 => t.tx_ptr,
                    0x548 => t.tx_max,
                    0x54C => t.tx_amount,
                    0x588 => u32::from(t.address),
                    _ => 0,
                }
            }
            base::TIMER0 => self.timers[0].read(now, off),
            base::TIMER1 => self.timers[1].read(now, off),
            base::WDT => match off {
                0x400 => u32::from(self.wdt_started),
                0x404 => 1,
                0x504 => self.wdt_crv,
                0x508 => self.wdt_rren,
                _ => 0,
            },
            base::QDEC => match off {
                0x500 => u32::from(self.qdec_enabled),
                0x514 => {
                    self.sample_qdec();
                    self.qdec_acc as u32
                }
                0x518 => self.qdec_accread as u32,
                _ => 0,
            },
            base::PWM0 | base::PWM1 => {
                let p = &self.pwm[usize::from(a & !0xFFF == base::PWM1)];
                match off {
                    0x500 => u32::from(p.enabled),
                    0x508 => p.top,
                    0x50C => p.prescaler,
                    0x520 => p.seq_ptr,
                    _ => 0,
                }
            }
            base::PPI => match off {
                0x500 => self.ppi_en,
                0x510..=0x5AC => {
                    let i = ((off - 0x510) / 8) as usize;
                    if off.is_multiple_of(8) {
                        self.ppi_eep[i]
                    } else {
                        self.ppi_tep[i]
                    }
                }
                _ => 0,
            },
            0x5000_0000 => {
                let (port, o) = if off >= 0x800 {
                    (1, off - 0x300)
                } else {
                    (0, off)
                };
                match o {
                    0x504 | 0x508 | 0x50C => self.out[port],
                    _ => 0,
                }
            }
            _ => {
                self.note_unmodelled(a);
                0
            }
        }
    }

    fn note_unmodelled(&mut self, a: u64) {
        if !self.unmodelled.contains(&a) {
            self.unmodelled.push(a);
        }
    }

    /// The bench writes a register (its memory-mapped write); `mem` reads
    /// and writes the RAM EasyDMA uses.
    pub fn write(&mut self, mem: &mut dyn Dma, addr: u64, size: usize, value: u64) {
        self.settle();
        let _ = size;
        let a = addr & !3;
        let v = value as u32;
        let off = a & 0xFFF;
        let now = self.now;
        match a & !0xFFF {
            base::CLOCK => match off {
                0x000 if v != 0 => self.hfclk_started = true,
                0x008 if v != 0 => self.lfclk_started = true,
                0x100 => self.hfclk_started &= v != 0,
                0x104 => self.lfclk_started &= v != 0,
                0x400 => self.resetreas &= !v,
                _ => {}
            },
            base::UARTE0 => self.write_uarte(mem, off, v),
            base::TWIM0 => self.write_twim(mem, off, v),
            base::TIMER0 => self.timers[0].write(now, off, v),
            base::TIMER1 => self.timers[1].write(now, off, v),
            base::WDT => match off {
                0x000 if v != 0 => {
                    self.wdt_started = true;
                    self.wdt_reloaded = now;
                }
                0x504 if !self.wdt_started => self.wdt_crv = v,
                0x508 if !self.wdt_started => self.wdt_rren = v,
                0x600..=0x61C if v == 0x6E52_4635 => {
                    // One handle enabled (RR[0]): its reload restarts the count.
                    self.wdt_reloaded = now;
                }
                _ => {}
            },
            base::QDEC => match off {
                0x000 if v != 0 => {
                    self.qdec_started = true;
                    self.qdec_taken = self.encoder_count;
                }
                0x008 | 0x00C if v != 0 => {
                    // READCLRACC, RDCLRACC: ACC to ACCREAD, cleared.
                    self.sample_qdec();
                    self.qdec_accread = self.qdec_acc;
                    self.qdec_taken += i64::from(self.qdec_acc);
                    self.qdec_acc = 0;
                }
                0x500 => self.qdec_enabled = v & 1 != 0,
                _ => {}
            },
            base::PWM0 | base::PWM1 => {
                let i = usize::from(a & !0xFFF == base::PWM1);
                let p = &mut self.pwm[i];
                match off {
                    0x004 if v != 0 => p.latched = None,
                    0x008 if v != 0 => {
                        let mut b = [0u8; 2];
                        mem.read(u64::from(p.seq_ptr), &mut b);
                        if p.latched.is_none() {
                            p.started_at = now;
                        }
                        p.latched = Some(u16::from_le_bytes(b));
                        p.starts += 1;
                        self.pwm_writes.push((now, i));
                    }
                    0x500 => {
                        p.enabled = v & 1 != 0;
                    }
                    0x508 => p.top = v & 0x7FFF,
                    0x50C => p.prescaler = v & 7,
                    0x520 => p.seq_ptr = v,
                    _ => {}
                }
            }
            base::PPI => match off {
                0x500 => self.ppi_en = v,
                0x504 => self.ppi_en |= v,
                0x508 => self.ppi_en &= !v,
                0x510..=0x5AC => {
                    let i = ((off - 0x510) / 8) as usize;
                    if off.is_multiple_of(8) {
                        self.ppi_eep[i] = v;
                    } else {
                        self.ppi_tep[i] = v;
                    }
                }
                _ => {}
            },
            0x5000_0000 => {
                let (port, o) = if off >= 0x800 {
                    (1, off - 0x300)
                } else {
                    (0, off)
                };
                match o {
                    0x504 => self.out[port] = v,
                    0x508 => self.out[port] |= v,
                    0x50C => self.out[port] &= !v,
                    _ => {}
                }
            }
            _ => self.note_unmodelled(a),
        }
    }

    /// The QDEC accumulator from the plant's count (saturating as the
    /// register does, −1024..1023).
    fn sample_qdec(&mut self) {
        if self.qdec_enabled && self.qdec_started {
            self.qdec_acc = (self.encoder_count - self.qdec_taken).clamp(-1024, 1023) as i32;
        }
    }

    /// An event at `addr` fired: the PPI channels listening to it trigger their tasks.
    fn event(&mut self, addr: u32) {
        for i in 0..20 {
            if self.ppi_en >> i & 1 != 0 && self.ppi_eep[i] == addr {
                let task = u64::from(self.ppi_tep[i]);
                let now = self.now;
                match task & !0xFFF {
                    base::TIMER0 => self.timers[0].write(now, task & 0xFFF, 1),
                    base::TIMER1 => self.timers[1].write(now, task & 0xFFF, 1),
                    _ => self.note_unmodelled(task),
                }
            }
        }
    }

    /// A byte arrived on RX.
    fn receive(&mut self, b: u8) {
        let u = &mut self.uarte;
        if !(u.enabled && u.rx_on) {
            self.rx_lost += 1;
            return;
        }
        let at = u64::from(u.rx_latched_ptr + u.rx_pos);
        let u_pos = (at, b);
        self.dma_out.push(u_pos);
        let u = &mut self.uarte;
        u.rx_pos += 1;
        u.ev_rxdrdy = true;
        let end = u.rx_pos >= u.rx_latched_max;
        self.event((base::UARTE0 + 0x108) as u32);
        if end {
            let u = &mut self.uarte;
            u.ev_endrx = true;
            if u.shorts & (1 << 5) != 0 {
                // ENDRX_STARTRX: again from the (re-latched) pointer.
                u.rx_latched_ptr = u.rx_ptr;
                u.rx_latched_max = u.rx_max;
                u.rx_pos = 0;
                u.ev_rxstarted = true;
            } else {
                u.rx_on = false;
            }
        }
    }

    fn write_uarte(&mut self, mem: &mut dyn Dma, off: u64, v: u32) {
        let now = self.now;
        let u = &mut self.uarte;
        match off {
            0x000 if v != 0 => {
                u.rx_on = true;
                u.rx_latched_ptr = u.rx_ptr;
                u.rx_latched_max = u.rx_max;
                u.rx_pos = 0;
                u.ev_rxstarted = true;
            }
            0x004 if v != 0 => u.rx_on = false,
            0x008 if v != 0 => {
                let mut bytes = vec![0u8; u.tx_max as usize];
                mem.read(u64::from(u.tx_ptr), &mut bytes);
                u.tx_amount = u.tx_max;
                u.ev_txstarted = true;
                if !bytes.is_empty() {
                    if u.tx_queue.is_empty() {
                        u.tx_next_at = now + UART_BYTE;
                    }
                    u.tx_queue.extend(bytes);
                } else {
                    u.ev_endtx = true;
                }
            }
            0x108 => u.ev_rxdrdy = v != 0,
            0x110 => u.ev_endrx = v != 0,
            0x120 => u.ev_endtx = v != 0,
            0x14C => u.ev_rxstarted = v != 0,
            0x150 => u.ev_txstarted = v != 0,
            0x200 => u.shorts = v,
            0x500 => u.enabled = v & 0xF == 8,
            0x534 => u.rx_ptr = v,
            0x538 => u.rx_max = v,
            0x544 => u.tx_ptr = v,
            0x548 => u.tx_max = v,
            _ => {}
        }
    }

    fn write_twim(&mut self, mem: &mut dyn Dma, off: u64, v: u32) {
        let now = self.now;
        let Periph {
            twim: t,
            mpu,
            burst_started,
            twim_pointer,
            burst_pending,
            ..
        } = self;
        match off {
            0x008 if v != 0 => {
                // STARTTX: the address byte, then the TX bytes.
                let ack = t.address == 0x68 && mpu.present && t.enabled;
                let mut bytes = vec![0u8; t.tx_max as usize];
                mem.read(u64::from(t.tx_ptr), &mut bytes);
                let mut cycles = 2 * I2C_BYTE / 9 + I2C_BYTE; // start + address
                if ack {
                    t.tx_amount = bytes.len() as u32;
                    cycles += I2C_BYTE * bytes.len() as u64;
                    if let Some((&reg, data)) = bytes.split_first() {
                        let reg = reg & 0x7F;
                        if data.is_empty() && reg == 0x3B {
                            mpu.bursts += 1;
                            burst_started.push(now);
                            *burst_pending = true;
                        }
                        for (k, &b) in data.iter().enumerate() {
                            mpu.regs[(usize::from(reg) + k) & 0x7F] = b;
                            mpu.writes += 1;
                        }
                        *twim_pointer = reg;
                    }
                    if t.shorts & (1 << 7) != 0 {
                        // LASTTX_STARTRX: repeated start, address, RX bytes.
                        cycles += I2C_BYTE + I2C_BYTE * u64::from(t.rx_max);
                    }
                } else {
                    t.tx_amount = 0;
                }
                t.pending_ack = ack;
                t.done_at = Some(now + cycles);
            }
            // STOP: the stop condition ends a transfer that is not running.
            0x014 if v != 0 && t.done_at.is_none() => t.ev_stopped = true,
            0x104 => t.ev_stopped = v != 0,
            0x124 => t.ev_error = v != 0,
            0x148 => t.ev_suspended = v != 0,
            0x15C => t.ev_lastrx = v != 0,
            0x160 => t.ev_lasttx = v != 0,
            0x200 => t.shorts = v,
            0x4C4 => t.errorsrc &= !v,
            0x500 => t.enabled = v & 0xF == 6,
            0x534 => t.rx_ptr = v,
            0x538 => t.rx_max = v,
            0x544 => t.tx_ptr = v,
            0x548 => t.tx_max = v,
            0x588 => t.address = (v & 0x7F) as u8,
            _ => {}
        }
    }

    /// The transfer's end: its bytes read into RAM, its events.
    fn finish_twim(&mut self) {
        let Periph {
            twim: t,
            mpu,
            twim_pointer,
            dma_out,
            ..
        } = self;
        if !t.pending_ack {
            t.errorsrc |= 1 << 1; // ANACK
            t.ev_error = true;
            return;
        }
        t.ev_lasttx = true;
        if t.shorts & (1 << 7) != 0 {
            let reg = usize::from(*twim_pointer);
            let n = t.rx_max as usize;
            for k in 0..n {
                dma_out.push((u64::from(t.rx_ptr) + k as u64, mpu.regs[(reg + k) & 0x7F]));
            }
            *twim_pointer = ((reg + n) & 0x7F) as u8;
            t.rx_amount = n as u32;
            t.ev_lastrx = true;
            if t.shorts & (1 << 12) != 0 {
                t.ev_stopped = true; // LASTRX_STOP
            }
        } else if t.shorts & (1 << 9) != 0 {
            t.ev_stopped = true; // LASTTX_STOP
        }
    }
}

/// RAM as EasyDMA sees it.
pub trait Dma {
    /// Reads `buf.len()` bytes at `addr`.
    fn read(&mut self, addr: u64, buf: &mut [u8]);
}
