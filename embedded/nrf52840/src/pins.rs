//! The pin map: the ATmega328P image's wiring (docs/FIRMWARE.md) on the
//! same Nano footprint, D-pins to nRF52840 ports as Arduino's variant for
//! the Nano 33 BLE maps them. The board is 3.3 V: a 5 V encoder needs a
//! divider or level shifter on D2/D3.

/// One pin's use (read by the documentation, not by the code).
#[allow(dead_code)]
pub struct PinUse {
    /// The Nano's label.
    pub label: &'static str,
    /// Port and pin on the nRF52840.
    pub port: &'static str,
    /// What is connected.
    pub use_: &'static str,
}

/// The whole map (main.rs takes D2, D3, D8, D12, D13, A4, A5 as typed HAL
/// pins; the board layer routes the rest by PSEL).
#[allow(dead_code)]
pub const PIN_MAP: [PinUse; 11] = [
    PinUse {
        label: "D0/RX",
        port: "P1.10",
        use_: "serial link RX (UARTE0), 115 200 Bd, 3.3 V",
    },
    PinUse {
        label: "D1/TX",
        port: "P1.03",
        use_: "serial link TX (UARTE0)",
    },
    PinUse {
        label: "D2",
        port: "P1.11",
        use_: "encoder A (QDEC)",
    },
    PinUse {
        label: "D3",
        port: "P1.12",
        use_: "encoder B (QDEC)",
    },
    PinUse {
        label: "D8",
        port: "P0.21",
        use_: "motor direction",
    },
    PinUse {
        label: "D9",
        port: "P0.27",
        use_: "servo signal (PWM0, 50 Hz)",
    },
    PinUse {
        label: "D11",
        port: "P1.01",
        use_: "motor PWM (PWM1, 15.7 kHz)",
    },
    PinUse {
        label: "D12",
        port: "P1.08",
        use_: "timing probe (high while awake)",
    },
    PinUse {
        label: "D13",
        port: "P0.13",
        use_: "run LED (the on-board LED_BUILTIN)",
    },
    PinUse {
        label: "A4/SDA",
        port: "P0.31",
        use_: "MPU6050 SDA (TWIM0, 400 kHz)",
    },
    PinUse {
        label: "A5/SCL",
        port: "P0.02",
        use_: "MPU6050 SCL",
    },
];

/// (port, pin) of each signal the board layer routes by PSEL.
/// Serial RX.
pub const UART_RX: (u8, u8) = (1, 10);
/// Serial TX.
pub const UART_TX: (u8, u8) = (1, 3);
/// Motor direction (a HAL pin; the panic handler clears it by name).
pub const MOTOR_DIR: (u8, u8) = (0, 21);
/// Servo signal.
pub const SERVO: (u8, u8) = (0, 27);
/// Motor PWM.
pub const MOTOR_PWM: (u8, u8) = (1, 1);
