#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::ping::{parse_device_data, parse_transducer, Splitter};

fuzz_target!(|data: &[u8]| {
    // The bytes arriving in pieces, as over UDP or serial; every frame decoded both ways.
    let mut s = Splitter::new(4096);
    for part in data.chunks(5) {
        s.push(part);
        while let Some(r) = s.pop() {
            if let Ok(f) = r {
                let _ = parse_device_data(&f);
                let _ = parse_transducer(&f);
            }
        }
    }
});
