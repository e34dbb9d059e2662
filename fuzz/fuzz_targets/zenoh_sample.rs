//! The zenoh sample decoder: the header (attachment) and a batch payload, as a subscriber
//! reads them from any peer.
#![no_main]
use libfuzzer_sys::fuzz_target;
use sonarflow_connectors::zenoh::{batch_items, Header};

fuzz_target!(|data: &[u8]| {
    // The first byte splits the input into an attachment and a payload.
    let cut = data.first().map_or(0, |&b| b as usize).min(data.len());
    let (header, payload) = data.split_at(cut);
    let _ = Header::decode(header);
    for item in batch_items(payload) {
        if let Ok((_, message)) = item {
            let _ = sonarflow_runtime::cbor::item_len(message);
        }
    }
});
