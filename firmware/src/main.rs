//! The runtime's whole tick on a bare-metal Cortex-M4, no heap: parse a
//! recorded TORCS sensor message, encode the observation, run the embedded
//! 29-300-600-3 policy, complete the action with the driver, emit the
//! datagram. For each message and backend it prints the action's bits over
//! semihosting; `tests/tests/firmware.rs` compares them with x86's.
//!
//!   cd firmware && cargo run --release    (QEMU mps2-an386)
#![no_std]
#![no_main]

use core::ptr::{addr_of, addr_of_mut};

use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use panic_semihosting as _;
use runtime::{policy::Backend, scr, Driver, DriverConfig, Model};

include!(concat!(env!("OUT_DIR"), "/embedded.rs"));

static MODEL: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/policy.model"));
static MESSAGES: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/messages.txt"));
static mut WEIGHTS: [f32; WEIGHTS_LEN] = [0.0; WEIGHTS_LEN];

/// faer needs the `alloc` crate; this allocator proves it never allocates.
#[cfg(feature = "faer")]
mod no_heap {
    use core::alloc::{GlobalAlloc, Layout};

    struct Refuse;

    // SAFETY: it never hands out memory.
    unsafe impl GlobalAlloc for Refuse {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            panic!("the tick allocated {} bytes", layout.size())
        }
        unsafe fn dealloc(&self, _: *mut u8, _: Layout) {}
    }

    #[global_allocator]
    static HEAP: Refuse = Refuse;
}

/// Written over the free stack before the ticks; what is left of it after
/// them gives the stack's high-water mark.
const PAINT: u32 = 0xC5C5_C5C5;

extern "C" {
    /// End of the statics (cortex-m-rt): the stack grows down towards it.
    static __euninit: u32;
    /// Top of the stack (cortex-m-rt).
    static _stack_start: u32;
}

fn paint_stack() {
    let bottom = addr_of!(__euninit) as usize;
    // Leave this function's own frame alone.
    let below_sp = cortex_m::register::msp::read() as usize - 256;
    let mut p = (bottom + 3) & !3;
    while p < below_sp {
        // SAFETY: free stack between the statics and the stack pointer.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
}

fn stack_used() -> usize {
    let bottom = (addr_of!(__euninit) as usize + 3) & !3;
    let top = addr_of!(_stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reads of the painted region, below the live stack.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    top - p
}

/// Ticks through every message with `backend`; with `print`, one line of
/// action bits per message (without, the pass measures the tick's stack).
fn run(backend: Backend, name: &str, weights: &mut [f32], print: bool) {
    let model = match Model::load(MODEL, weights) {
        Ok(m) => m.with_backend(backend),
        Err(e) => {
            hprintln!("model: {:?}", e);
            debug::exit(debug::EXIT_FAILURE);
            return;
        }
    };
    let mut driver = Driver::new(Some(model), DriverConfig::default());
    let mut out = [0u8; 256];
    for (i, message) in MESSAGES.split(|&b| b == b'\n').enumerate() {
        let Ok(sensors) = scr::parse_sensors(message) else {
            if print {
                hprintln!("{} {} unreadable", name, i);
            }
            continue;
        };
        let a = driver.tick(&sensors);
        let len = a.emit(&mut out).unwrap_or(0);
        if print {
            hprintln!(
                "{} {} {:08x} {:08x} {:08x} {:08x} {} {}",
                name,
                i,
                a.accel.to_bits(),
                a.brake.to_bits(),
                a.steer.to_bits(),
                a.clutch.to_bits(),
                a.gear,
                len
            );
        }
    }
}

/// The stack a tick needs: every message ticked with nothing printed
/// (`Model::load` included).
fn tick_stack(backend: Backend, weights: &mut [f32]) -> usize {
    paint_stack();
    run(backend, "", weights, false);
    stack_used()
}

#[entry]
fn main() -> ! {
    // SAFETY: the one reference to WEIGHTS, taken once at start-up.
    let weights: &mut [f32] = unsafe { &mut *addr_of_mut!(WEIGHTS) };
    let reference_stack = tick_stack(Backend::Reference, weights);
    let pulp_stack = tick_stack(Backend::ActiveColumns, weights);
    hprintln!("tick stack: reference {} bytes, pulp {} bytes", reference_stack, pulp_stack);
    paint_stack();
    run(Backend::Reference, "reference", weights, true);
    run(Backend::ActiveColumns, "pulp", weights, true);
    #[cfg(feature = "faer")]
    run(Backend::Faer, "faer", weights, true);
    hprintln!("stack with printing {} bytes", stack_used());
    hprintln!("model {} bytes, weights {} bytes", MODEL.len(), WEIGHTS_LEN * 4);
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::wfi();
    }
}
