#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::oculus::{parse_simple_ping, Reader};

fuzz_target!(|data: &[u8]| {
    for _ in Reader::new("fuzz.raw", data) {}
    let _ = parse_simple_ping(data);
});
