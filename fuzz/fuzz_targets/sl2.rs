#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::sl2::Sl2Reader;

fuzz_target!(|data: &[u8]| {
    if let Ok(reader) = Sl2Reader::new("fuzz.sl2", data) {
        for _ in reader {}
    }
});
