//! The pin map: every pin the firmware uses, in one table (docs/FIRMWARE.md
//! has the wiring). The drivers take their register fields from here.

/// One pin's use (read by the documentation, not by the code).
#[allow(dead_code)]
pub struct PinUse {
    /// The Nano's label.
    pub nano: &'static str,
    /// Port and bit on the ATmega328P.
    pub port: &'static str,
    /// What is connected.
    pub signal: &'static str,
}

/// The whole map (kept for documentation and the wiring table).
#[allow(dead_code)]
pub const PIN_MAP: [PinUse; 11] = [
    PinUse {
        nano: "D0",
        port: "PD0 (RXD)",
        signal: "HC-05 TXD (commands in)",
    },
    PinUse {
        nano: "D1",
        port: "PD1 (TXD)",
        signal: "HC-05 RXD (telemetry out)",
    },
    PinUse {
        nano: "D2",
        port: "PD2 (INT0)",
        signal: "encoder A",
    },
    PinUse {
        nano: "D3",
        port: "PD3 (INT1)",
        signal: "encoder B",
    },
    PinUse {
        nano: "D8",
        port: "PB0",
        signal: "motor driver DIR",
    },
    PinUse {
        nano: "D9",
        port: "PB1 (OC1A)",
        signal: "servo signal, 50 Hz",
    },
    PinUse {
        nano: "D11",
        port: "PB3 (OC2A)",
        signal: "motor driver PWM, 7.8 kHz",
    },
    PinUse {
        nano: "D12",
        port: "PB4",
        signal: "timing probe: high while the loop is awake",
    },
    PinUse {
        nano: "D13",
        port: "PB5",
        signal: "LED: on while the loop is closed (running)",
    },
    PinUse {
        nano: "A4",
        port: "PC4 (SDA)",
        signal: "MPU6050 SDA",
    },
    PinUse {
        nano: "A5",
        port: "PC5 (SCL)",
        signal: "MPU6050 SCL",
    },
];

// Each pin as its field of the port's registers (PORTx, DDRx, PINx share
// the bit names): `pins::servo!(w).set_bit()` on DDRB's writer.

/// Encoder A: PD2 (INT0).
macro_rules! encoder_a {
    ($r:expr) => {
        $r.pd2()
    };
}
/// Encoder B: PD3 (INT1).
macro_rules! encoder_b {
    ($r:expr) => {
        $r.pd3()
    };
}
/// The motor direction: PB0.
macro_rules! motor_dir {
    ($r:expr) => {
        $r.pb0()
    };
}
/// The servo output: PB1 (OC1A).
macro_rules! servo {
    ($r:expr) => {
        $r.pb1()
    };
}
/// The motor PWM output: PB3 (OC2A).
macro_rules! motor_pwm {
    ($r:expr) => {
        $r.pb3()
    };
}
/// The timing probe (high while awake): PB4.
macro_rules! awake {
    ($r:expr) => {
        $r.pb4()
    };
}
/// The run LED (on while running): PB5.
macro_rules! run_led {
    ($r:expr) => {
        $r.pb5()
    };
}
/// SDA: PC4 (internal pull-up on; the MPU6050 board has its own).
macro_rules! sda {
    ($r:expr) => {
        $r.pc4()
    };
}
/// SCL: PC5 (internal pull-up on).
macro_rules! scl {
    ($r:expr) => {
        $r.pc5()
    };
}
pub(crate) use {awake, encoder_a, encoder_b, motor_dir, motor_pwm, run_led, scl, sda, servo};
