#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::imagenex852::Reader852;

fuzz_target!(|data: &[u8]| {
    if let Ok(reader) = Reader852::new("fuzz.852", data) {
        for _ in reader {}
    }
});
