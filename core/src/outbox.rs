//! A fixed-capacity outbox: what a pure tick core has to say (rows,
//! events, timings), kept until its driver drains it after each call. No
//! heap; sized by the core for the most one call produces.

/// Up to `N` items of `T`, oldest first.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outbox<T: Copy, const N: usize> {
    items: [T; N],
    len: usize,
}

impl<T: Copy + Default, const N: usize> Default for Outbox<T, N> {
    fn default() -> Self {
        Self { items: [T::default(); N], len: 0 }
    }
}

impl<T: Copy, const N: usize> Outbox<T, N> {
    /// Empty, its slots filled with `blank` (never handed out).
    pub fn new(blank: T) -> Self {
        Self { items: [blank; N], len: 0 }
    }

    /// Keep `item`. The owner sizes `N` for the most one call produces and
    /// is drained after each call, so a full outbox does not happen; were
    /// it to, the item is dropped rather than the tick stalled.
    pub fn push(&mut self, item: T) {
        if self.len < N {
            self.items[self.len] = item;
            self.len += 1;
        }
    }

    /// Hand every item to `f`, oldest first, and empty the outbox.
    pub fn drain(&mut self, mut f: impl FnMut(T)) {
        for item in &self.items[..self.len] {
            f(*item);
        }
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drains_in_order_and_drops_beyond_capacity() {
        let mut o = Outbox::<u32, 2>::new(0);
        o.push(1);
        o.push(2);
        o.push(3);
        let mut got = vec![];
        o.drain(|v| got.push(v));
        assert_eq!(got, [1, 2]);
        o.drain(|v| got.push(v));
        assert_eq!(got, [1, 2], "drained means empty");
    }
}
