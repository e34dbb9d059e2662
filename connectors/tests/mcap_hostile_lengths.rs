//! A recording whose records claim more than they hold must not make the reader allocate what
//! they claim. Every allocation of this test binary is watched: the largest one is the figure.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Watched;
static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Watched {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        LARGEST.fetch_max(new, Ordering::Relaxed);
        unsafe { System.realloc(p, l, new) }
    }
}

#[global_allocator]
static A: Watched = Watched;

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// A file: the magic, then one record (opcode, u64 length, body).
fn file(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut f = MAGIC.to_vec();
    f.push(opcode);
    f.extend_from_slice(&(body.len() as u64).to_le_bytes());
    f.extend_from_slice(body);
    f
}

/// The fuzzer's find, rebuilt: a 178-byte header record whose profile string claims
/// 0xFFFF0000 bytes (the crate reserved 4 GiB for it).
#[test]
fn a_header_claiming_a_4_gib_string_is_an_error_not_an_allocation() {
    let mut body = 0xFFFF_0000u32.to_le_bytes().to_vec();
    body.resize(178, 0);
    let f = file(0x01, &body);
    LARGEST.store(0, Ordering::Relaxed);
    let r = sonarflow_connectors::mcap::source::scan(&f[..]);
    let largest = LARGEST.load(Ordering::Relaxed);
    assert!(largest < 4 << 20, "largest allocation {largest} bytes");
    let e = r
        .err()
        .expect("a header claiming 4 GiB was accepted")
        .to_string();
    assert!(
        e.contains("header record: `profile` claims 4294901760 bytes"),
        "{e}"
    );
}

/// The same with a channel's topic (after a valid header), read by the replaying stream.
#[test]
fn a_channel_topic_claiming_more_than_its_record_ends_the_stream() {
    let mut header = 4u32.to_le_bytes().to_vec();
    header.extend_from_slice(b"test");
    header.extend_from_slice(&0u32.to_le_bytes());
    let mut f = file(0x01, &header);
    let mut channel = vec![1, 0, 0, 0];
    channel.extend_from_slice(&0xF000_0000u32.to_le_bytes());
    channel.resize(64, 0);
    f.push(0x04);
    f.extend_from_slice(&(channel.len() as u64).to_le_bytes());
    f.extend_from_slice(&channel);
    LARGEST.store(0, Ordering::Relaxed);
    let items: Vec<_> = sonarflow_connectors::mcap::source::messages(&f[..]).collect();
    let largest = LARGEST.load(Ordering::Relaxed);
    assert!(largest < 4 << 20, "largest allocation {largest} bytes");
    assert_eq!(items.len(), 1);
    let e = items[0].as_ref().expect_err("accepted").to_string();
    assert!(
        e.contains("channel record: `topic` claims 4026531840 bytes, 56 left"),
        "{e}"
    );
}

/// The fuzzer's second find, rebuilt: an attachment record too short for its CRC made the
/// crate slice past its end (a panic, which ended `inspect`); now it is an error.
#[test]
fn an_attachment_without_room_for_its_crc_is_an_error_not_a_panic() {
    let mut body = vec![0u8; 16];
    body.extend_from_slice(&[0; 8]); // empty name and media type
    body.extend_from_slice(&0u64.to_le_bytes()); // data length, then nothing
    let mut f = file(0x01, &[0; 8]);
    f.push(0x09);
    f.extend_from_slice(&(body.len() as u64).to_le_bytes());
    f.extend_from_slice(&body);
    let r = std::panic::catch_unwind(|| {
        sonarflow_connectors::mcap::source::messages(&f[..]).collect::<Vec<_>>()
    });
    let items = r.expect("the reader panicked");
    let e = items[0].as_ref().expect_err("accepted").to_string();
    assert!(
        e.contains("attachment record: `data_len and crc` claims 12 bytes, 8 left"),
        "{e}"
    );
}
