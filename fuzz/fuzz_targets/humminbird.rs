#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::humminbird::{DatFile, SonReader};

fuzz_target!(|data: &[u8]| {
    let _ = DatFile::parse("fuzz.DAT", data);
    if let Ok(reader) = SonReader::new("fuzz.SON", data) {
        for _ in reader {}
    }
});
