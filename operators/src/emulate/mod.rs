//! Device emulators: programs that speak a sonar's network protocol byte for byte on loopback
//! (or any address), serving recorded frames, for testing live sources without hardware and
//! for users who want to try a graph before the device is on the bench (`sonarflow emulate`).

pub mod oculus;
pub mod ping360;
