#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::oculus::{parse_simple_ping, parse_status, Fire, Reader, Splitter};

fuzz_target!(|data: &[u8]| {
    for _ in Reader::new("fuzz.raw", data) {}
    let _ = parse_simple_ping(data);
    let _ = parse_status(data);
    let _ = Fire::parse(data);
    // The live path: the same bytes arriving in pieces.
    let mut s = Splitter::new(1 << 16);
    for part in data.chunks(7) {
        s.push(part);
        while let Some(m) = s.pop() {
            let _ = parse_simple_ping(&m);
        }
    }
});
