//! USART0 at 115 200 baud (U2X0, UBRR0 = 16), 8N1, interrupt-driven: the
//! receive interrupt fills `RX`, the data-register-empty interrupt drains
//! `TX`. Both rings live behind a critical-section mutex.

use avr_device::atmega328p::USART0;
use avr_device::interrupt::{self, Mutex};
use core::cell::RefCell;

/// A byte ring of capacity `N - 1`.
pub struct Ring<const N: usize> {
    buf: [u8; N],
    head: u8,
    tail: u8,
}

impl<const N: usize> Ring<N> {
    const fn new() -> Self {
        Self {
            buf: [0; N],
            head: 0,
            tail: 0,
        }
    }
    fn next(i: u8) -> u8 {
        ((i as usize + 1) % N) as u8
    }
    fn push(&mut self, b: u8) -> bool {
        let n = Self::next(self.head);
        if n == self.tail {
            return false;
        }
        self.buf[self.head as usize] = b;
        self.head = n;
        true
    }
    fn pop(&mut self) -> Option<u8> {
        if self.head == self.tail {
            return None;
        }
        let b = self.buf[self.tail as usize];
        self.tail = Self::next(self.tail);
        Some(b)
    }
    fn free(&self) -> usize {
        (self.tail as usize + N - self.head as usize - 1) % N
    }
}

/// Received bytes not yet read, a power of two. The loop drains it at every
/// wake-up while it sleeps (each 1 ms tick, each byte) and at the start of
/// every period, so it must hold what arrives while the loop is awake: 63
/// bytes are 5.5 ms at 115 200 baud, four command frames at once; the PC's
/// session sends one frame per half period at most
/// (`spherebot_link::session`). Bytes that find it full are lost (a
/// command cut off fails its CRC and is dropped, never misread).
static RX: Mutex<RefCell<Ring<64>>> = Mutex::new(RefCell::new(Ring::new()));
/// Bytes queued for sending: one telemetry frame (87 B) and some slack; a
/// power of two, so that the index wraps without a division in the interrupt.
static TX: Mutex<RefCell<Ring<128>>> = Mutex::new(RefCell::new(Ring::new()));

/// Starts the port.
pub fn init(usart: &USART0) {
    // U2X0 before UBRR0: the chip does not care, but simavr takes the
    // rate at the UBRR0 write.
    usart.ucsr0a().write(|w| w.u2x0().set_bit());
    // 16 MHz / (8 · (16 + 1)) = 117 647 Bd, 2.1 % from 115 200 (datasheet §19.11).
    usart.ubrr0().write(|w| w.set(16));
    usart.ucsr0c().write(|w| {
        w.umsel0().usart_async().upm0().disabled().usbs0().stop1();
        w.ucsz0().chr8()
    });
    usart
        .ucsr0b()
        .write(|w| w.rxcie0().set_bit().rxen0().set_bit().txen0().set_bit());
}

#[avr_device::interrupt(atmega328p)]
fn USART_RX() {
    // SAFETY: the interrupt owns the data register's read side.
    let usart = unsafe { &*USART0::ptr() };
    let b = usart.udr0().read().bits();
    interrupt::free(|cs| {
        // A full ring drops the byte: the link decoder resynchronises.
        let _ = RX.borrow(cs).borrow_mut().push(b);
    });
}

#[avr_device::interrupt(atmega328p)]
fn USART_UDRE() {
    // SAFETY: the interrupt owns the data register's write side.
    let usart = unsafe { &*USART0::ptr() };
    interrupt::free(|cs| match TX.borrow(cs).borrow_mut().pop() {
        Some(b) => usart.udr0().write(|w| w.set(b)),
        None => usart.ucsr0b().modify(|_, w| w.udrie0().clear_bit()),
    });
}

/// The next received byte, if any.
pub fn read() -> Option<u8> {
    interrupt::free(|cs| RX.borrow(cs).borrow_mut().pop())
}

/// Queues `bytes` whole, or nothing when the ring lacks room (returns false:
/// a telemetry frame is dropped rather than sent in part).
pub fn write_all(usart: &USART0, bytes: &[u8]) -> bool {
    interrupt::free(|cs| {
        let mut tx = TX.borrow(cs).borrow_mut();
        if tx.free() < bytes.len() {
            return false;
        }
        for &b in bytes {
            tx.push(b);
        }
        // The data-register-empty interrupt drains the ring.
        usart.ucsr0b().modify(|_, w| w.udrie0().set_bit());
        true
    })
}
