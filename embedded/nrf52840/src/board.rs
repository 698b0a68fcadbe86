//! The Nano 33 BLE under spherebot-app's [`Board`]: TWIM0 to the MPU6050
//! (nrf52840-hal's blocking transfers), QDEC for the encoder (the HAL's
//! driver), PWM0 for the servo (50 Hz, 1 µs steps), PWM1 and a GPIO for
//! the motor bridge, UARTE0 for the link (EasyDMA both ways: a 256-byte
//! receive ring whose fill TIMER1 counts through PPI, so that no byte is
//! lost while the period computes; one frame sent in the background),
//! TIMER0 as the microsecond clock and the period tick.
//!
//! Where the HAL has no driver for the use (the ring, the sequences, the
//! free-running compare) the board writes the PAC's registers by field
//! name; a field the PAC leaves `unsafe` (a raw number: a pointer, a
//! count, a pin) carries a comment saying why its value is right.

use crate::pins;
use core::sync::atomic::{compiler_fence, Ordering};
use embedded_hal::digital::OutputPin;
use nrf52840_hal::gpio::{Output, Pin, PushPull};
use nrf52840_hal::pac;
use nrf52840_hal::ppi::{ConfigurablePpi, Ppi, Ppi0};
use nrf52840_hal::qdec::Qdec;
use nrf52840_hal::twim::Twim;
use spherebot_app::{Board, BusError};

/// The receive ring, bytes (a power of two: the count's low bits index it).
pub const RX_RING: usize = 256;
/// The transmit buffer, bytes (one telemetry frame).
pub const TX_BUFFER: usize = 128;
/// PWM0's top at 1 MHz: the servo's 20 ms frame.
pub const SERVO_TOP: u16 = 20_000;
/// PWM1's top at 16 MHz: 15.7 kHz, four counts per duty step.
pub const MOTOR_TOP: u16 = 1_020;
/// A PWM sequence word's POLARITY bit (bit 15, the rest its COMPARE):
/// set, the output starts high and falls at the compare value.
pub const FALLING_EDGE: u16 = 1 << 15;

/// The RAM the peripherals' EasyDMA reads and writes.
pub struct Dma {
    /// UARTE0's receive ring.
    pub rx: [u8; RX_RING],
    /// UARTE0's transmit buffer.
    pub tx: [u8; TX_BUFFER],
    /// PWM0's sequence: the servo's compare value.
    pub servo: [u16; 1],
    /// PWM1's sequence: the motor's compare value.
    pub motor: [u16; 1],
}

/// The board's peripherals.
pub struct Nano33Ble {
    pub(crate) twim: Twim<pac::TWIM0>,
    pub(crate) qdec: Qdec,
    pub(crate) pwm0: pac::PWM0,
    pub(crate) pwm1: pac::PWM1,
    pub(crate) uarte: pac::UARTE0,
    pub(crate) timer0: pac::TIMER0,
    pub(crate) timer1: pac::TIMER1,
    pub(crate) motor_dir: Pin<Output<PushPull>>,
    pub(crate) led: Pin<Output<PushPull>>,
    pub(crate) awake: Pin<Output<PushPull>>,
    pub(crate) dma: &'static mut Dma,
    /// The encoder's count so far (QDEC's accumulator is emptied every period).
    count: i32,
    /// Bytes of the ring already read.
    rx_read: u32,
    /// A transmission was started (ENDTX not yet seen).
    tx_busy: bool,
}

/// Connects a PSEL register to the pin map's `(port, pin)`.
macro_rules! connect {
    ($psel:expr, $at:expr) => {{
        let (port, pin): (u8, u8) = $at;
        // SAFETY: the pin map's pins fit PIN's 5 bits (checked at compile
        // time below); the reserved bits written 0, as nrf-hal writes them.
        unsafe {
            $psel.write_with_zero(|w| {
                w.pin()
                    .bits(pin)
                    .port()
                    .bit(port == 1)
                    .connect()
                    .connected()
            })
        }
    }};
}

// The PSEL fields hold the pin map's pins: port 0 or 1, pin below 32.
const _: () = {
    let routed = [pins::UART_RX, pins::UART_TX, pins::SERVO, pins::MOTOR_PWM];
    let mut i = 0;
    while i < routed.len() {
        assert!(routed[i].0 <= 1 && routed[i].1 < 32);
        i += 1;
    }
};
// outputs_off clears P0.21 by its field name.
const _: () = assert!(pins::MOTOR_DIR.0 == 0 && pins::MOTOR_DIR.1 == 21);

impl Nano33Ble {
    /// Configures every peripheral; the outputs start off (servo at
    /// neutral, motor at zero duty, direction low).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        twim: Twim<pac::TWIM0>,
        qdec: Qdec,
        pwm0: pac::PWM0,
        pwm1: pac::PWM1,
        uarte: pac::UARTE0,
        timer0: pac::TIMER0,
        timer1: pac::TIMER1,
        mut ppi0: Ppi0,
        motor_dir: Pin<Output<PushPull>>,
        led: Pin<Output<PushPull>>,
        awake: Pin<Output<PushPull>>,
        dma: &'static mut Dma,
    ) -> Self {
        // TIMER0: 1 MHz, 32 bits, free running (the clock and the tick).
        timer0.mode.write(|w| w.mode().timer());
        timer0.bitmode.write(|w| w.bitmode()._32bit());
        // SAFETY: 16 MHz / 2^4 = 1 MHz (PRESCALER is 0..=9).
        timer0.prescaler.write(|w| unsafe { w.prescaler().bits(4) });
        timer0.tasks_clear.write(|w| w.tasks_clear().set_bit());
        timer0.tasks_start.write(|w| w.tasks_start().set_bit());

        // QDEC (its pins and 128 µs sampling set by main): no LED,
        // debounce off (the encoder's edges are clean), started.
        qdec.debounce(false);
        qdec.enable();

        // PWM0: the servo, 1 MHz up-counter, top 20 000 (20 ms), one
        // common compare value; the output high for the value's µs.
        dma.servo = [(spherebot_app::NEUTRAL / 2) | FALLING_EDGE];
        connect!(pwm0.psel.out[0], pins::SERVO);
        pwm0.mode.write(|w| w.updown().up());
        pwm0.prescaler.write(|w| w.prescaler().div_16());
        // SAFETY: COUNTERTOP is 15 bits; SERVO_TOP is below 32 768.
        pwm0.countertop
            .write(|w| unsafe { w.countertop().bits(SERVO_TOP) });
        pwm0.decoder
            .write(|w| w.load().common().mode().refresh_count());
        pwm0.loop_.write(|w| w.cnt().disabled());
        // SAFETY: EasyDMA reads the sequence from RAM: `dma` is a static's.
        pwm0.seq0
            .ptr
            .write(|w| unsafe { w.ptr().bits(dma.servo.as_ptr() as u32) });
        // SAFETY: the sequence is one word (dma.servo).
        pwm0.seq0.cnt.write(|w| unsafe { w.cnt().bits(1) });
        pwm0.seq0.refresh.write(|w| w.cnt().continuous());
        // SAFETY: no delay after the sequence (0 is ENDDELAY's reset value).
        pwm0.seq0.enddelay.write(|w| unsafe { w.cnt().bits(0) });
        pwm0.enable.write(|w| w.enable().enabled());
        pwm0.tasks_seqstart[0].write(|w| w.tasks_seqstart().set_bit());

        // PWM1: the motor, 16 MHz, top 1 020; zero duty.
        dma.motor = [FALLING_EDGE];
        connect!(pwm1.psel.out[0], pins::MOTOR_PWM);
        pwm1.mode.write(|w| w.updown().up());
        pwm1.prescaler.write(|w| w.prescaler().div_1());
        // SAFETY: COUNTERTOP is 15 bits; MOTOR_TOP is below 32 768.
        pwm1.countertop
            .write(|w| unsafe { w.countertop().bits(MOTOR_TOP) });
        pwm1.decoder
            .write(|w| w.load().common().mode().refresh_count());
        pwm1.loop_.write(|w| w.cnt().disabled());
        // SAFETY: EasyDMA reads the sequence from RAM: `dma` is a static's.
        pwm1.seq0
            .ptr
            .write(|w| unsafe { w.ptr().bits(dma.motor.as_ptr() as u32) });
        // SAFETY: the sequence is one word (dma.motor).
        pwm1.seq0.cnt.write(|w| unsafe { w.cnt().bits(1) });
        pwm1.seq0.refresh.write(|w| w.cnt().continuous());
        // SAFETY: no delay after the sequence (0 is ENDDELAY's reset value).
        pwm1.seq0.enddelay.write(|w| unsafe { w.cnt().bits(0) });
        pwm1.enable.write(|w| w.enable().enabled());
        pwm1.tasks_seqstart[0].write(|w| w.tasks_seqstart().set_bit());

        // UARTE0: 115 200 Bd, 8N1, no flow control.
        connect!(uarte.psel.txd, pins::UART_TX);
        connect!(uarte.psel.rxd, pins::UART_RX);
        uarte.psel.rts.write(|w| w.connect().disconnected());
        uarte.psel.cts.write(|w| w.connect().disconnected());
        uarte.baudrate.write(|w| w.baudrate().baud115200());
        uarte
            .config
            .write(|w| w.hwfc().disabled().parity().excluded());
        uarte.enable.write(|w| w.enable().enabled());
        // TIMER1 counts received bytes: PPI channel 0, RXDRDY → COUNT.
        timer1.mode.write(|w| w.mode().counter());
        timer1.bitmode.write(|w| w.bitmode()._32bit());
        timer1.tasks_clear.write(|w| w.tasks_clear().set_bit());
        timer1.tasks_start.write(|w| w.tasks_start().set_bit());
        ppi0.set_event_endpoint(&uarte.events_rxdrdy);
        ppi0.set_task_endpoint(&timer1.tasks_count);
        ppi0.enable();
        // The ring: the same buffer again each time it fills (ENDRX → STARTRX).
        // SAFETY: EasyDMA writes the ring in RAM: `dma` is a static's.
        uarte
            .rxd
            .ptr
            .write(|w| unsafe { w.ptr().bits(dma.rx.as_ptr() as u32) });
        // SAFETY: the ring's length, which MAXCNT's 16 bits hold.
        uarte
            .rxd
            .maxcnt
            .write(|w| unsafe { w.maxcnt().bits(RX_RING as u16) });
        uarte.shorts.write(|w| w.endrx_startrx().enabled());
        compiler_fence(Ordering::SeqCst);
        uarte.tasks_startrx.write(|w| w.tasks_startrx().set_bit());

        Self {
            twim,
            qdec,
            pwm0,
            pwm1,
            uarte,
            timer0,
            timer1,
            motor_dir,
            led,
            awake,
            dma,
            count: 0,
            rx_read: 0,
            tx_busy: false,
        }
    }

    /// The period tick at `at` (TIMER0 µs): COMPARE[0] fires then.
    pub fn set_tick(&mut self, at: u32) {
        // SAFETY: any 32-bit value is a compare value (BITMODE 32).
        self.timer0.cc[0].write(|w| unsafe { w.cc().bits(at) });
    }

    /// The tick has come (and is cleared).
    pub fn tick_passed(&mut self) -> bool {
        if self.timer0.events_compare[0]
            .read()
            .events_compare()
            .bit_is_set()
        {
            self.timer0.events_compare[0].reset();
            true
        } else {
            false
        }
    }

    /// The timing probe (D12): high while the period computes.
    pub fn awake(&mut self, on: bool) {
        let _ = if on {
            self.awake.set_high()
        } else {
            self.awake.set_low()
        };
    }
}

/// Outputs off from anywhere (the panic handler): servo neutral, motor
/// at zero duty, direction low.
pub fn outputs_off(dma: &mut Dma) {
    // SAFETY: the program is over or not yet begun; nothing else drives
    // PWM0, PWM1 or the direction pin.
    let p = unsafe { pac::Peripherals::steal() };
    dma.servo = [(spherebot_app::NEUTRAL / 2) | FALLING_EDGE];
    dma.motor = [FALLING_EDGE];
    compiler_fence(Ordering::SeqCst);
    p.PWM0.tasks_seqstart[0].write(|w| w.tasks_seqstart().set_bit());
    p.PWM1.tasks_seqstart[0].write(|w| w.tasks_seqstart().set_bit());
    // pins::MOTOR_DIR, P0.21 (asserted above).
    p.P0.outclr.write(|w| w.pin21().clear());
}

impl Board for Nano33Ble {
    const ID: spherebot_link::boot::BoardId = spherebot_link::boot::BoardId::Nano33Ble;

    fn i2c_write(&mut self, address: u8, bytes: &[u8]) -> Result<(), BusError> {
        self.twim.write(address, bytes).map_err(|_| BusError)
    }

    fn i2c_read(&mut self, address: u8, register: u8, buf: &mut [u8]) -> Result<(), BusError> {
        self.twim
            .write_then_read(address, &[register], buf)
            .map_err(|_| BusError)
    }

    fn encoder_count(&mut self) -> i32 {
        let delta = i32::from(self.qdec.read());
        self.count = self.count.wrapping_add(delta);
        self.count
    }

    fn set_servo_half_us(&mut self, half_us: u16) {
        self.dma.servo = [(half_us / 2).min(SERVO_TOP) | FALLING_EDGE];
        compiler_fence(Ordering::SeqCst);
        self.pwm0.tasks_seqstart[0].write(|w| w.tasks_seqstart().set_bit());
    }

    fn set_motor_duty(&mut self, duty: i16) {
        let _ = if duty < 0 {
            self.motor_dir.set_high()
        } else {
            self.motor_dir.set_low()
        };
        let counts = (duty.unsigned_abs() * 4).min(MOTOR_TOP);
        self.dma.motor = [counts | FALLING_EDGE];
        compiler_fence(Ordering::SeqCst);
        self.pwm1.tasks_seqstart[0].write(|w| w.tasks_seqstart().set_bit());
    }

    fn read_byte(&mut self) -> Option<u8> {
        self.timer1.tasks_capture[0].write(|w| w.tasks_capture().set_bit());
        let received = self.timer1.cc[0].read().cc().bits();
        if received == self.rx_read {
            return None;
        }
        compiler_fence(Ordering::SeqCst);
        let b = self.dma.rx[self.rx_read as usize % RX_RING];
        self.rx_read = self.rx_read.wrapping_add(1);
        Some(b)
    }

    fn write(&mut self, bytes: &[u8]) -> bool {
        if self.tx_busy {
            if self.uarte.events_endtx.read().events_endtx().bit_is_clear() {
                return false;
            }
            self.uarte.events_endtx.reset();
            self.tx_busy = false;
        }
        if bytes.len() > TX_BUFFER {
            return false;
        }
        self.dma.tx[..bytes.len()].copy_from_slice(bytes);
        // SAFETY: EasyDMA reads the frame from RAM: `dma` is a static's.
        self.uarte
            .txd
            .ptr
            .write(|w| unsafe { w.ptr().bits(self.dma.tx.as_ptr() as u32) });
        // SAFETY: at most TX_BUFFER (checked above), which MAXCNT's 16 bits hold.
        self.uarte
            .txd
            .maxcnt
            .write(|w| unsafe { w.maxcnt().bits(bytes.len() as u16) });
        compiler_fence(Ordering::SeqCst);
        self.uarte
            .tasks_starttx
            .write(|w| w.tasks_starttx().set_bit());
        self.tx_busy = true;
        true
    }

    fn micros(&mut self) -> u32 {
        self.timer0.tasks_capture[1].write(|w| w.tasks_capture().set_bit());
        self.timer0.cc[1].read().cc().bits()
    }

    fn run_led(&mut self, on: bool) {
        let _ = if on {
            self.led.set_high()
        } else {
            self.led.set_low()
        };
    }
}
