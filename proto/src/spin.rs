//! Spin-then-park waiting for a network answer.
//!
//! A thread that sleeps waiting for a loopback message and is woken on an
//! idle core costs tens of microseconds here (a round trip of a few dozen
//! microseconds takes three times as long on an idle machine as on a busy
//! one, `docs/benchmarks.md`). [`spin_then_park`] polls the future in a loop
//! that lets the runtime poll its sockets without sleeping (each
//! `yield_now`), for at most `spin`, and then waits for it normally: at most
//! `spin` of CPU traded for that wake-up.

use std::future::Future;
use std::task::Poll;
use std::time::{Duration, Instant};

/// `fut`, polled between yields for up to `spin`, then awaited.
pub async fn spin_then_park<F: Future>(fut: F, spin: Duration) -> F::Output {
    let mut fut = std::pin::pin!(fut);
    if spin.is_zero() {
        return fut.await;
    }
    let until = Instant::now() + spin;
    let mut polls = 0u32;
    loop {
        if let Poll::Ready(v) = std::future::poll_fn(|cx| Poll::Ready(fut.as_mut().poll(cx))).await {
            return v;
        }
        if Instant::now() >= until {
            return fut.await;
        }
        polls = polls.wrapping_add(1);
        if polls.is_multiple_of(32) {
            // Now and then give the core to another runnable thread (on a
            // machine with few cores, the one this spin is waiting for).
            std::thread::yield_now();
        }
        tokio::task::yield_now().await;
    }
}

#[cfg(test)]
mod tests {
    use super::spin_then_park;
    use std::time::{Duration, Instant};

    #[test]
    fn gives_the_answer_whether_it_comes_during_the_spin_or_after() {
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
        rt.block_on(async {
            let (tx, rx) = tokio::sync::oneshot::channel();
            tokio::spawn(async move {
                tokio::time::sleep(Duration::from_millis(20)).await;
                tx.send(7).unwrap();
            });
            let t = Instant::now();
            assert_eq!(spin_then_park(rx, Duration::from_micros(300)).await.unwrap(), 7);
            assert!(t.elapsed() >= Duration::from_millis(20));
            let (tx, rx) = tokio::sync::oneshot::channel();
            tokio::spawn(async move { tx.send(8).unwrap() });
            assert_eq!(spin_then_park(rx, Duration::from_millis(50)).await.unwrap(), 8);
            assert_eq!(spin_then_park(async { 9 }, Duration::ZERO).await, 9);
        });
    }
}
