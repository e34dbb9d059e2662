//! sonarflow's own CBOR decoder (`sonarflow_runtime::cbor`), which decodes what arrives from
//! the network and from recordings, into the message types that travel most.
#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::msg::{EchoPing, LandmarkList, NavState, SidescanPing, SonarMap};
use sonarflow_runtime::cbor::{from_slice, item_len};

fuzz_target!(|data: &[u8]| {
    let _ = item_len(data);
    let _ = from_slice::<SidescanPing>(data);
    let _ = from_slice::<EchoPing>(data);
    let _ = from_slice::<NavState>(data);
    let _ = from_slice::<LandmarkList>(data);
    let _ = from_slice::<SonarMap>(data);
});
