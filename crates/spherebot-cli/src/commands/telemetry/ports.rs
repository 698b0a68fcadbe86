//! Port discovery: the serial ports of this computer, and the one a robot
//! is likely on when `--port` is not given.
//!
//! The robot's link is the board's UART (D0/D1) through an HC-05 (a
//! Bluetooth port, /dev/rfcommN once bound) or a USB-serial adapter on the
//! bench (docs/HARDWARE.md). The Nano 33 BLE's own USB port is for
//! flashing only (the image does not speak on it), and the machine's
//! built-in UARTs (PCI, platform) are never guessed.

use serialport::{SerialPortInfo, SerialPortType};

/// A port as one line of `--list-ports`: its name, its kind, and what
/// USB says it is.
pub fn describe(p: &SerialPortInfo) -> String {
    format!("{}  {}", p.port_name, kind(p))
}

/// A port in a sentence: its name, then its kind in parentheses.
pub fn mention(p: &SerialPortInfo) -> String {
    format!("{} ({})", p.port_name, kind(p))
}

/// A port's kind, and what USB says it is.
fn kind(p: &SerialPortInfo) -> String {
    match &p.port_type {
        SerialPortType::UsbPort(u) => {
            let mut s = format!("USB {:04x}:{:04x}", u.vid, u.pid);
            for text in [&u.manufacturer, &u.product].into_iter().flatten() {
                s.push(' ');
                s.push_str(text);
            }
            if let Some(board) = known_board(u.vid, u.pid) {
                s.push_str(&format!(" ({board})"));
            }
            s
        }
        SerialPortType::BluetoothPort => "Bluetooth".to_string(),
        SerialPortType::PciPort => "PCI (built in)".to_string(),
        SerialPortType::Unknown => "built in".to_string(),
    }
}

/// The Nano 33 BLE's own USB (application and bootloader): for flashing.
fn is_nano33ble_usb(vid: u16, pid: u16) -> bool {
    vid == 0x2341 && (pid == 0x805A || pid == 0x005A)
}

/// What spherebot knows of a USB serial device.
fn known_board(vid: u16, pid: u16) -> Option<&'static str> {
    if is_nano33ble_usb(vid, pid) {
        return Some("the Nano 33 BLE's own USB: flashing only, the link is on D0/D1");
    }
    match (vid, pid) {
        (0x0403, 0x6001) | (0x1A86, 0x7523) | (0x10C4, 0xEA60) => {
            Some("a USB-serial chip: a classic Nano's, or an adapter on D0/D1")
        }
        _ => None,
    }
}

/// Whether the robot's link could be on `p`: Bluetooth, or USB other than
/// the Nano 33 BLE's own.
fn could_be_a_robot(p: &SerialPortInfo) -> bool {
    match &p.port_type {
        SerialPortType::BluetoothPort => true,
        SerialPortType::UsbPort(u) => !is_nano33ble_usb(u.vid, u.pid),
        SerialPortType::PciPort | SerialPortType::Unknown => false,
    }
}

/// The serial ports of this computer, sorted by name.
pub fn available() -> Result<Vec<SerialPortInfo>, String> {
    // serialport's Linux scan without libudev panics when sysfs has no tty
    // class (a container without /sys): no ports then.
    #[cfg(target_os = "linux")]
    if !std::path::Path::new("/sys/class/tty").is_dir() {
        return Ok(Vec::new());
    }
    let mut ports =
        serialport::available_ports().map_err(|e| format!("cannot list the serial ports: {e}"))?;
    ports.sort_by(|a, b| a.port_name.cmp(&b.port_name));
    Ok(ports)
}

/// The port to use when none was given: the only USB or Bluetooth one,
/// or an error naming what there is.
pub fn choose(ports: &[SerialPortInfo]) -> Result<&SerialPortInfo, String> {
    let candidates: Vec<&SerialPortInfo> = ports.iter().filter(|p| could_be_a_robot(p)).collect();
    match candidates.as_slice() {
        [one] => Ok(one),
        [] => Err(if ports.is_empty() {
            "telemetry: no --port given and this computer has no serial port (connect the robot by USB or pair its Bluetooth module)".to_string()
        } else {
            format!(
                "telemetry: no --port given and no Bluetooth or USB-serial port here (ports: {}); give one with --port",
                ports.iter().map(mention).collect::<Vec<_>>().join("; ")
            )
        }),
        many => Err(format!(
            "telemetry: no --port given and {} ports could be the robot's: {}; give one with --port",
            many.len(),
            many.iter().map(|p| mention(p)).collect::<Vec<_>>().join("; ")
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serialport::UsbPortInfo;

    fn usb(name: &str, vid: u16, pid: u16) -> SerialPortInfo {
        SerialPortInfo {
            port_name: name.to_string(),
            port_type: SerialPortType::UsbPort(UsbPortInfo {
                vid,
                pid,
                serial_number: None,
                manufacturer: Some("Arduino".to_string()),
                product: None,
            }),
        }
    }

    fn plain(name: &str, port_type: SerialPortType) -> SerialPortInfo {
        SerialPortInfo {
            port_name: name.to_string(),
            port_type,
        }
    }

    #[test]
    fn the_only_usb_or_bluetooth_port_is_chosen() {
        let ports = [
            plain("/dev/ttyS0", SerialPortType::PciPort),
            usb("/dev/ttyACM0", 0x2341, 0x805A),
            usb("/dev/ttyUSB0", 0x1A86, 0x7523),
            plain("/dev/ttyS1", SerialPortType::Unknown),
        ];
        // The Nano 33 BLE's own USB is not the link.
        assert_eq!(choose(&ports).unwrap().port_name, "/dev/ttyUSB0");
        assert_eq!(
            describe(&ports[1]),
            "/dev/ttyACM0  USB 2341:805a Arduino (the Nano 33 BLE's own USB: flashing only, the link is on D0/D1)"
        );
        let bt = [plain("/dev/rfcomm0", SerialPortType::BluetoothPort)];
        assert_eq!(choose(&bt).unwrap().port_name, "/dev/rfcomm0");
    }

    #[test]
    fn none_or_several_is_one_line_naming_them() {
        let e = choose(&[]).unwrap_err();
        assert!(e.contains("no serial port"), "{e}");
        let e = choose(&[plain("/dev/ttyS0", SerialPortType::PciPort)]).unwrap_err();
        assert!(e.contains("/dev/ttyS0") && e.contains("--port"), "{e}");
        let e = choose(&[usb("/dev/ttyACM0", 0x2341, 0x805A)]).unwrap_err();
        assert!(e.contains("/dev/ttyACM0") && e.contains("--port"), "{e}");
        let two = [
            usb("/dev/ttyUSB0", 0x0403, 0x6001),
            plain("/dev/rfcomm0", SerialPortType::BluetoothPort),
        ];
        let e = choose(&two).unwrap_err();
        assert!(
            e.contains("2 ports") && e.contains("/dev/ttyUSB0") && e.contains("/dev/rfcomm0"),
            "{e}"
        );
        for e in [choose(&[]).unwrap_err(), choose(&two).unwrap_err()] {
            assert!(!e.contains('\n'));
        }
    }
}
