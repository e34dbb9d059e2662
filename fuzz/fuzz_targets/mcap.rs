//! MCAP recordings as `source.mcap` and `inspect` read them (streaming, CRCs checked).
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = sonarflow_connectors::mcap::source::scan(data);
});
