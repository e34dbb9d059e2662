//! Decoding messages from CBOR: sonarflow's slice decoder (`sonarflow_runtime::cbor`) against
//! ciborium's `from_reader_with_buffer` (with its scratch reused), in the same run, on the
//! bytes ciborium writes: a 64 B and a 64 KB byte string (what `benches/zenoh.rs` sends), and
//! a simulated side-scan ping (2 × 1000 f32 bins, a navigation fix). Every decoded value is
//! checked against the original before timing. Ratios are printed at the end.

use criterion::{Criterion, Throughput};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use sonarflow::runtime::cbor;
use sonarflow_operators::msg::SidescanPing;
use sonarflow_operators::sim::sidescan::{SideScanSim, SimConfig};
use std::sync::Mutex;
use std::time::Duration;

#[derive(Clone, Serialize, Deserialize, PartialEq, Debug)]
struct Blob {
    #[serde(with = "serde_bytes")]
    bytes: Vec<u8>,
}

static RATIOS: Mutex<Vec<(String, f64, f64)>> = Mutex::new(Vec::new());

fn ciborium_decode<T: DeserializeOwned>(bytes: &[u8], scratch: &mut [u8]) -> T {
    ciborium::de::from_reader_with_buffer(bytes, scratch).expect("ciborium decodes")
}

fn case<T>(c: &mut Criterion, name: &str, value: &T)
where
    T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug,
{
    let mut bytes = Vec::new();
    ciborium::into_writer(value, &mut bytes).expect("encodes");
    let mut scratch = vec![0u8; bytes.len().clamp(4096, 1 << 20)];
    assert_eq!(&cbor::from_slice::<T>(&bytes).expect("decodes"), value);
    assert_eq!(&ciborium_decode::<T>(&bytes, &mut scratch), value);
    let mut g = c.benchmark_group(format!("cbor_decode/{name}"));
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.measurement_time(Duration::from_secs(3));
    g.warm_up_time(Duration::from_secs(1));
    let time = |f: &mut dyn FnMut()| {
        // Best of 5 runs of a fixed count, for the printed ratio.
        let n = (2_000_000 / bytes.len().max(64)).max(20);
        (0..5)
            .map(|_| {
                let t = std::time::Instant::now();
                for _ in 0..n {
                    f();
                }
                t.elapsed().as_secs_f64() / n as f64
            })
            .fold(f64::INFINITY, f64::min)
    };
    g.bench_function("ciborium", |b| {
        b.iter(|| ciborium_decode::<T>(std::hint::black_box(&bytes), &mut scratch))
    });
    g.bench_function("sonarflow", |b| {
        b.iter(|| cbor::from_slice::<T>(std::hint::black_box(&bytes)).expect("decodes"))
    });
    g.finish();
    let base = time(&mut || {
        std::hint::black_box(ciborium_decode::<T>(
            std::hint::black_box(&bytes),
            &mut scratch,
        ));
    });
    let ours = time(&mut || {
        std::hint::black_box(cbor::from_slice::<T>(std::hint::black_box(&bytes)).ok());
    });
    RATIOS
        .lock()
        .unwrap()
        .push((format!("{name} ({} B)", bytes.len()), base, ours));
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    case(&mut c, "blob_64B", &Blob { bytes: vec![7; 64] });
    case(
        &mut c,
        "blob_64KB",
        &Blob {
            bytes: vec![7; 64 << 10],
        },
    );
    let mut sim = SideScanSim::new(SimConfig::default()).expect("scenario");
    let ping: SidescanPing = sim.ping(10).ping;
    case(&mut c, "sidescan_ping", &ping);
    c.final_summary();
    for (name, base, ours) in RATIOS.lock().unwrap().iter() {
        println!(
            "ratio: cbor decode {name}: ciborium {:.2} us, sonarflow {:.2} us, ciborium / sonarflow = {:.2}",
            base * 1e6,
            ours * 1e6,
            base / ours
        );
    }
}
