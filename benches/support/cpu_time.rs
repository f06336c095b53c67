//! CPU-time clocks for criterion, shared by the benches: on a shared, loaded 2-core
//! machine only the benchmark's own CPU time gives a fair "per core" figure.
//! Include with `#[path = "support/cpu_time.rs"] mod cpu_time;`.
#![allow(dead_code)]

use criterion::Throughput;
use criterion::measurement::{Measurement, ValueFormatter};

/// Reads a POSIX CPU-time clock, in nanoseconds.
fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid, writable timespec; the clock id is a constant.
    let rc = unsafe { libc::clock_gettime(clock, &mut t) };
    assert_eq!(rc, 0, "clock_gettime({clock}) failed");
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// CPU time of the whole process (all threads), ns.
pub fn process_cpu_ns() -> u64 {
    clock_ns(libc::CLOCK_PROCESS_CPUTIME_ID)
}

/// CPU time of the calling thread, ns.
pub fn thread_cpu_ns() -> u64 {
    clock_ns(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// Criterion measurement by CPU time: of the whole process ([`CpuTime`]) or of the
/// benchmarking thread alone ([`ThreadCpuTime`], for single-core figures).
pub struct CpuTime;

/// Criterion measurement by the calling thread's CPU time.
pub struct ThreadCpuTime;

/// A criterion measurement reading a nanosecond CPU clock (written once for both clocks).
macro_rules! cpu_measurement {
    ($name:ident, $clock:ident) => {
        impl Measurement for $name {
            type Intermediate = u64;
            type Value = u64;
            fn start(&self) -> u64 {
                $clock()
            }
            fn end(&self, start: u64) -> u64 {
                $clock() - start
            }
            fn add(&self, a: &u64, b: &u64) -> u64 {
                a + b
            }
            fn zero(&self) -> u64 {
                0
            }
            fn to_f64(&self, v: &u64) -> f64 {
                *v as f64
            }
            fn formatter(&self) -> &dyn ValueFormatter {
                &CpuNanos
            }
        }
    };
}

cpu_measurement!(ThreadCpuTime, thread_cpu_ns);
cpu_measurement!(CpuTime, process_cpu_ns);

/// Formats CPU nanoseconds.
pub struct CpuNanos;

impl ValueFormatter for CpuNanos {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (div, unit) = match typical {
            t if t < 1e3 => (1.0, "ns cpu"),
            t if t < 1e6 => (1e3, "µs cpu"),
            t if t < 1e9 => (1e6, "ms cpu"),
            _ => (1e9, "s cpu"),
        };
        values.iter_mut().for_each(|v| *v /= div);
        unit
    }
    fn scale_throughputs(&self, _typical: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        let n = match t {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => *n,
            _ => 1,
        } as f64;
        // Elements per CPU-second, in millions.
        values.iter_mut().for_each(|v| *v = n * 1e3 / *v);
        "Melem/cpu-s"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}
