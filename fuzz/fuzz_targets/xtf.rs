#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_operators::formats::xtf::XtfReader;
use std::sync::Arc;

fuzz_target!(|data: &[u8]| {
    if let Ok(reader) = XtfReader::new("fuzz.xtf", data) {
        for _ in reader {}
    }
    let _ = sonarflow_operators::sources::xtf::convert(
        "fuzz.xtf",
        data,
        Default::default(),
        Arc::new(Default::default()),
    );
});
