//! The spherebot Nano 33 BLE firmware's simulation in the loop: the very
//! ELF on unicorn's Cortex-M4 ([`bench`]) with the nRF52840's peripherals
//! modelled at the register level ([`nrf`]), in the controller's place in
//! spherebot-sim's run loop (spherebot_sim::run::simulate_image: the
//! decoupled or the 3D plant).

pub mod bench;
pub mod elf;
pub mod nrf;
