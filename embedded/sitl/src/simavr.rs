//! A thin layer over `simavr-ffi`: one ATmega328P at 16 MHz running an ELF
//! image, with simavr's pacing sleep replaced by a no-op, and the IRQ and
//! cycle-timer hooks the virtual devices use.

use simavr_ffi as ffi;
use std::ffi::{c_void, CString};
use std::path::Path;

/// The chip's clock, Hz.
pub const CLOCK_HZ: u64 = 16_000_000;

/// simavr's `AVR_IOCTL_DEF(a, b, c, d)`.
pub const fn ioctl(a: u8, b: u8, c: u8, d: u8) -> u32 {
    ((a as u32) << 24) | ((b as u32) << 16) | ((c as u32) << 8) | d as u32
}

/// simavr's `TWI_COND_*` message bits.
pub mod twi {
    /// START (or repeated START) with the address byte.
    pub const START: u8 = 1 << 0;
    /// STOP.
    pub const STOP: u8 = 1 << 1;
    /// The address phase.
    pub const ADDR: u8 = 1 << 2;
    /// Acknowledge.
    pub const ACK: u8 = 1 << 3;
    /// A byte written by the master.
    pub const WRITE: u8 = 1 << 4;
    /// A byte read by the master.
    pub const READ: u8 = 1 << 5;
    /// simavr's `avr_twi_msg_t` packed in an IRQ value: msg, addr, data.
    pub fn unpack(v: u32) -> (u8, u8, u8) {
        ((v >> 8) as u8, (v >> 16) as u8, (v >> 24) as u8)
    }
    /// The IRQ value of a reply.
    pub fn pack(msg: u8, addr: u8, data: u8) -> u32 {
        (u32::from(msg) << 8) | (u32::from(addr) << 16) | (u32::from(data) << 24)
    }
}

/// A cycle-timer callback: returns the absolute cycle to fire again, or 0.
pub type TimerFn = unsafe extern "C" fn(*mut ffi::avr_t, u64, *mut c_void) -> u64;
/// An IRQ notification callback.
pub type NotifyFn = unsafe extern "C" fn(*mut ffi::avr_irq_t, u32, *mut c_void);

unsafe extern "C" fn no_sleep(_: *mut ffi::avr_t, _: u64) {}

/// simavr's log lines ("Loaded N bytes of Flash ...") would interleave with
/// the tool's one-line output; errors come back through return values.
unsafe extern "C" fn no_log(
    _: *mut ffi::avr_t,
    _: i32,
    _: *const std::ffi::c_char,
    _: *mut ffi::__va_list_tag,
) {
}

/// One simulated chip.
pub struct Avr {
    raw: *mut ffi::avr_t,
}

impl Avr {
    /// An ATmega328P at 16 MHz with `elf` loaded and reset.
    pub fn load(elf: &Path) -> Result<Avr, String> {
        let path = CString::new(elf.as_os_str().as_encoded_bytes())
            .map_err(|_| format!("{}: path contains a NUL byte", elf.display()))?;
        if !elf.is_file() {
            return Err(format!("{}: no such firmware file", elf.display()));
        }
        // SAFETY: plain C calls on freshly allocated, zeroed structures.
        unsafe {
            ffi::avr_global_logger_set(Some(no_log));
            let mut fw: ffi::elf_firmware_t = std::mem::zeroed();
            if ffi::elf_read_firmware(path.as_ptr(), &mut fw) != 0 {
                return Err(format!("{}: simavr cannot read this ELF", elf.display()));
            }
            let name = CString::new("atmega328p").unwrap();
            let raw = ffi::avr_make_mcu_by_name(name.as_ptr());
            if raw.is_null() {
                return Err("simavr has no atmega328p model".into());
            }
            // An image beyond the 328P's 32 KiB of flash or 2 KiB of RAM
            // (the Nano image, linked for more, for measuring only: it
            // does not fit the chip) gets a 64 KiB flash and RAM up to its
            // stack's top; the core, its timing and its 2-byte return
            // addresses are the 328P's either way.
            let image = crate::image::Image::read(elf)?;
            if image.flash() > u64::from((*raw).flashend) + 1 {
                (*raw).flashend = 0xFFFF;
            }
            if image.stack_top > usize::from((*raw).ramend) {
                (*raw).ramend = image.stack_top as u16;
            }
            ffi::avr_init(raw);
            fw.frequency = CLOCK_HZ as u32;
            ffi::avr_load_firmware(raw, &mut fw);
            (*raw).frequency = CLOCK_HZ as u32;
            (*raw).sleep = Some(no_sleep);
            let avr = Avr { raw };
            avr.quiet_uart();
            Ok(avr)
        }
    }

    /// The raw pointer, for callbacks.
    pub fn raw(&self) -> *mut ffi::avr_t {
        self.raw
    }

    /// No stdio echo and no polling sleep on UART0 (needed again after a reset).
    pub fn quiet_uart(&self) {
        let mut flags: u32 = 0;
        // SAFETY: the documented ioctl with a u32 argument.
        unsafe {
            ffi::avr_ioctl(
                self.raw,
                ioctl(b'u', b'a', b's', b'0'),
                &mut flags as *mut u32 as *mut c_void,
            );
        }
    }

    /// Runs one instruction (or one sleep to the next timer); the CPU state.
    pub fn step(&self) -> i32 {
        // SAFETY: `raw` is a live, initialised chip.
        unsafe { ffi::avr_run(self.raw) }
    }

    /// The chip's cycle counter (zeroed by a reset).
    pub fn cycle(&self) -> u64 {
        // SAFETY: reading a field of the live chip.
        unsafe { (*self.raw).cycle }
    }

    /// The data space (registers, I/O, SRAM), 0 ..= RAMEND.
    pub fn data(&self) -> &[u8] {
        // SAFETY: simavr allocates ramend + 1 bytes of data space.
        unsafe { std::slice::from_raw_parts((*self.raw).data, usize::from((*self.raw).ramend) + 1) }
    }

    /// The IRQ `index` of the module answering `ctl`.
    pub fn irq(&self, ctl: u32, index: i32) -> *mut ffi::avr_irq_t {
        // SAFETY: a lookup; null when the module has none.
        unsafe { ffi::avr_io_getirq(self.raw, ctl, index) }
    }

    /// Calls `f(param)` whenever `irq` is raised.
    ///
    /// # Safety
    /// `param` must stay valid while the chip runs.
    pub unsafe fn notify(&self, irq: *mut ffi::avr_irq_t, f: NotifyFn, param: *mut c_void) {
        ffi::avr_irq_register_notify(irq, Some(f), param);
    }

    /// Fires `f` at absolute cycle `when`.
    ///
    /// # Safety
    /// `param` must stay valid while the timer is registered.
    pub unsafe fn timer_at(&self, when: u64, f: TimerFn, param: *mut c_void) {
        ffi::avr_cycle_timer_register(self.raw, when.saturating_sub(self.cycle()), Some(f), param);
    }

    /// Removes the timer `f` with `param`.
    ///
    /// # Safety
    /// As for [`Avr::timer_at`].
    pub unsafe fn cancel(&self, f: TimerFn, param: *mut c_void) {
        ffi::avr_cycle_timer_cancel(self.raw, Some(f), param);
    }
}

/// Raises `irq` with `value`.
///
/// # Safety
/// `irq` must belong to a live chip.
pub unsafe fn raise(irq: *mut ffi::avr_irq_t, value: u32) {
    ffi::avr_raise_irq(irq, value);
}

impl Drop for Avr {
    fn drop(&mut self) {
        // SAFETY: the chip is not used after this.
        unsafe { ffi::avr_terminate(self.raw) };
    }
}

/// CPU states returned by [`Avr::step`].
pub mod state {
    /// The program ended (sleep with interrupts off).
    pub const DONE: i32 = simavr_ffi::cpu_Done as i32;
    /// The core crashed (bad opcode, stack overflow into I/O, ...).
    pub const CRASHED: i32 = simavr_ffi::cpu_Crashed as i32;
}
