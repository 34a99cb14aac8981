//! A bounded single-producer single-consumer ring of `Copy` values, allocated once, for
//! [`super::Simulation::run_pipelined`]: the controller thread pushes each tick's command,
//! the plant thread pops them in order.
//!
//! No `unsafe`: every slot is a `Mutex<T>`, but the two indices make sure the producer and
//! the consumer never touch the same slot at once, so each lock is uncontended (one atomic
//! swap in, one out). Waiting spins briefly and then yields, so neither side pays a system
//! call to wake the other on the hot path. Pushing or popping never allocates.
//!
//! Either side dropping its [`Producer`] / [`Consumer`] (normally or while unwinding) closes
//! the ring: a closed ring refuses pushes, and pops return what was queued and then `None`,
//! so a panic on one side never leaves the other waiting forever.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// An index on its own cache line (the two sides write different ones).
#[repr(align(128))]
struct Padded(AtomicUsize);

pub(crate) struct Ring<T> {
    slots: Box<[Mutex<T>]>,
    /// Values popped so far (written by the consumer only).
    head: Padded,
    /// Values pushed so far (written by the producer only).
    tail: Padded,
    closed: AtomicBool,
}

impl<T: Copy> Ring<T> {
    /// A ring of `capacity ≥ 1` slots, each filled with `fill` (allocates once, here).
    pub fn new(capacity: usize, fill: T) -> Self {
        let n = capacity.max(1);
        Self {
            slots: (0..n).map(|_| Mutex::new(fill)).collect(),
            head: Padded(AtomicUsize::new(0)),
            tail: Padded(AtomicUsize::new(0)),
            closed: AtomicBool::new(false),
        }
    }

    /// The two ends. Use each from one thread only.
    pub fn split(&self) -> (Producer<'_, T>, Consumer<'_, T>) {
        (
            Producer {
                ring: self,
                tail: 0,
                head_seen: 0,
            },
            Consumer {
                ring: self,
                head: 0,
                tail_seen: 0,
            },
        )
    }

    fn slot(&self, i: usize) -> std::sync::MutexGuard<'_, T> {
        let m = &self.slots[i % self.slots.len()];
        m.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// Spin a little, then give the core away.
fn backoff(spins: &mut u32) {
    if *spins < 64 {
        *spins += 1;
        std::hint::spin_loop();
    } else {
        std::thread::yield_now();
    }
}

pub(crate) struct Producer<'a, T: Copy> {
    ring: &'a Ring<T>,
    tail: usize,
    /// The consumer's index as last read (refreshed only when the ring looks full).
    head_seen: usize,
}

impl<T: Copy> Producer<'_, T> {
    /// Queues `v`, waiting while the ring is full. `false` (and `v` dropped) once the
    /// consumer has gone.
    pub fn push(&mut self, v: T) -> bool {
        let cap = self.ring.slots.len();
        let mut spins = 0;
        while self.tail - self.head_seen >= cap {
            if self.ring.closed.load(Ordering::Acquire) {
                return false;
            }
            self.head_seen = self.ring.head.0.load(Ordering::Acquire);
            if self.tail - self.head_seen >= cap {
                backoff(&mut spins);
            }
        }
        *self.ring.slot(self.tail) = v;
        self.tail += 1;
        self.ring.tail.0.store(self.tail, Ordering::Release);
        true
    }
}

impl<T: Copy> Drop for Producer<'_, T> {
    fn drop(&mut self) {
        self.ring.closed.store(true, Ordering::Release);
    }
}

pub(crate) struct Consumer<'a, T: Copy> {
    ring: &'a Ring<T>,
    head: usize,
    /// The producer's index as last read (refreshed only when the ring looks empty).
    tail_seen: usize,
}

impl<T: Copy> Consumer<'_, T> {
    /// The next value in push order, waiting while the ring is empty; `None` once it is
    /// empty and the producer has gone.
    pub fn pop(&mut self) -> Option<T> {
        let mut spins = 0;
        while self.head == self.tail_seen {
            // Read `closed` before `tail`: a producer that pushed and then closed is seen
            // with its last push.
            let closed = self.ring.closed.load(Ordering::Acquire);
            self.tail_seen = self.ring.tail.0.load(Ordering::Acquire);
            if self.head == self.tail_seen {
                if closed {
                    return None;
                }
                backoff(&mut spins);
            }
        }
        let v = *self.ring.slot(self.head);
        self.head += 1;
        self.ring.head.0.store(self.head, Ordering::Release);
        Some(v)
    }
}

impl<T: Copy> Drop for Consumer<'_, T> {
    fn drop(&mut self) {
        self.ring.closed.store(true, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_arrive_in_order_across_threads() {
        for cap in [1, 2, 7, 64] {
            let ring = Ring::new(cap, 0u64);
            let (mut p, mut c) = ring.split();
            let n = 20_000u64;
            let sum = std::thread::scope(|s| {
                s.spawn(move || {
                    for i in 1..=n {
                        assert!(p.push(i));
                    }
                });
                let mut expect = 1;
                while let Some(v) = c.pop() {
                    assert_eq!(v, expect);
                    expect += 1;
                }
                expect - 1
            });
            assert_eq!(sum, n, "capacity {cap}");
        }
    }

    #[test]
    fn a_gone_consumer_stops_the_producer() {
        let ring = Ring::new(2, 0u8);
        let (mut p, c) = ring.split();
        drop(c);
        // (What fits is still taken; the next push that would wait is refused.)
        assert!(p.push(1) && p.push(2));
        assert!(!p.push(3));
        // And a gone producer ends the consumer after what was queued.
        let ring = Ring::new(4, 0u8);
        let (mut p, mut c) = ring.split();
        assert!(p.push(5));
        drop(p);
        assert_eq!(c.pop(), Some(5));
        assert_eq!(c.pop(), None);
    }
}
