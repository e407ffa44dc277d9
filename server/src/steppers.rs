//! Stepper threads: a few OS threads, off the async runtime, that run
//! session calls of moderate cost (a one-copy Minitaur step, ~0.3 ms) and
//! spin for a short while after each one before they sleep.
//!
//! The blocking pool wakes a sleeping thread for every call (tens of
//! microseconds on this project's machine, `docs/benchmarks.md`); a
//! single-env client's next step comes within about 100 us of the answer, so
//! a stepper that spins that long picks it up at once. A call is handed to a
//! stepper only when one is idle; otherwise the caller falls back to the
//! blocking pool, so a busy server behaves as before and no call waits for a
//! stepper.

use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Work handed to a stepper.
pub(crate) type Job = Box<dyn FnOnce() + Send + 'static>;

const IDLE: u8 = 0;
const CLAIMED: u8 = 1;

struct Slot {
    /// IDLE: free for a job; CLAIMED: a job was given and has not finished.
    state: AtomicU8,
    /// Set with the job, cleared when the stepper takes it (read while spinning).
    ready: AtomicBool,
    job: Mutex<Option<Job>>,
    wake: Condvar,
    /// Set when the [`Steppers`] are dropped: the thread ends.
    stop: AtomicBool,
}

/// The stepper threads (they end when this is dropped, after their job).
pub(crate) struct Steppers {
    slots: Vec<Arc<Slot>>,
}

impl std::fmt::Debug for Steppers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Steppers").field("threads", &self.slots.len()).finish()
    }
}

impl Steppers {
    /// `threads` steppers (0: none, every call goes to the blocking pool),
    /// each spinning `spin` after a job.
    pub(crate) fn new(threads: usize, spin: Duration) -> Self {
        let slots: Vec<Arc<Slot>> = (0..threads)
            .map(|_| {
                Arc::new(Slot {
                    state: AtomicU8::new(IDLE),
                    ready: AtomicBool::new(false),
                    job: Mutex::new(None),
                    wake: Condvar::new(),
                    stop: AtomicBool::new(false),
                })
            })
            .collect();
        for (i, slot) in slots.iter().enumerate() {
            let slot = Arc::clone(slot);
            std::thread::Builder::new()
                .name(format!("pmtg-stepper-{i}"))
                .spawn(move || run(&slot, spin))
                .expect("spawn a stepper thread");
        }
        Self { slots }
    }

    /// Hands `job` to an idle stepper, or gives it back when none is idle.
    pub(crate) fn try_run(&self, job: Job) -> Result<(), Job> {
        for slot in &self.slots {
            if slot.state.compare_exchange(IDLE, CLAIMED, Ordering::AcqRel, Ordering::Acquire).is_ok() {
                let mut held = slot.job.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                *held = Some(job);
                slot.ready.store(true, Ordering::Release);
                drop(held);
                slot.wake.notify_one();
                return Ok(());
            }
        }
        Err(job)
    }
}

impl Drop for Steppers {
    fn drop(&mut self) {
        for slot in &self.slots {
            let held = slot.job.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            slot.stop.store(true, Ordering::Release);
            drop(held);
            slot.wake.notify_one();
        }
    }
}

fn run(slot: &Slot, spin: Duration) {
    while !slot.stop.load(Ordering::Acquire) {
        // Spin for the next job, then sleep until one comes.
        let until = Instant::now() + spin;
        let mut polls = 0u32;
        while !slot.ready.load(Ordering::Acquire) && Instant::now() < until {
            polls += 1;
            if polls.is_multiple_of(64) {
                // Give the core to another runnable thread (the client, on a
                // machine with few cores) now and then.
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
        let job = {
            let mut held = slot.job.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            while held.is_none() {
                if slot.stop.load(Ordering::Acquire) {
                    return;
                }
                held = slot.wake.wait(held).unwrap_or_else(std::sync::PoisonError::into_inner);
            }
            slot.ready.store(false, Ordering::Release);
            held.take().expect("a job")
        };
        // Jobs catch their own panics (`Registry::with_session`).
        job();
        slot.state.store(IDLE, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::Steppers;
    use std::sync::mpsc;
    use std::time::Duration;

    #[test]
    fn runs_jobs_and_gives_one_back_when_every_stepper_is_busy() {
        let steppers = Steppers::new(1, Duration::from_micros(200));
        let (tx, rx) = mpsc::channel();
        let (release_tx, release_rx) = mpsc::channel::<()>();
        let t = tx.clone();
        assert!(
            steppers
                .try_run(Box::new(move || {
                    release_rx.recv().unwrap();
                    t.send(1).unwrap();
                }))
                .is_ok()
        );
        // The only stepper is busy: the next job comes back to the caller.
        let t = tx.clone();
        let back = steppers.try_run(Box::new(move || t.send(2).unwrap()));
        assert!(back.is_err());
        release_tx.send(()).unwrap();
        assert_eq!(rx.recv_timeout(Duration::from_secs(5)).unwrap(), 1);
        // Idle again (spinning or asleep): it takes jobs, many in a row.
        for k in 0..100 {
            let t = tx.clone();
            let mut job: super::Job = Box::new(move || t.send(10 + k).unwrap());
            loop {
                match steppers.try_run(job) {
                    Ok(()) => break,
                    Err(j) => {
                        job = j;
                        std::thread::yield_now();
                    }
                }
            }
            assert_eq!(rx.recv_timeout(Duration::from_secs(5)).unwrap(), 10 + k);
        }
        // One that sleeps first is woken.
        std::thread::sleep(Duration::from_millis(5));
        let t = tx.clone();
        assert!(steppers.try_run(Box::new(move || t.send(99).unwrap())).is_ok());
        assert_eq!(rx.recv_timeout(Duration::from_secs(5)).unwrap(), 99);
    }

    #[test]
    fn no_steppers_gives_every_job_back() {
        let steppers = Steppers::new(0, Duration::ZERO);
        assert!(steppers.try_run(Box::new(|| {})).is_err());
    }
}
