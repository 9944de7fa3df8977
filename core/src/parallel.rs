//! Both cores for work that splits into independent pieces (the axes of a run, the body axes
//! of a synthesis): each piece draws from random streams of its own, so the results are the
//! bits one thread computes, whatever the scheduling.

/// `f` of each item, all but the first on a thread of its own (the first on this one); a
/// panic in one is raised here.
pub fn on_threads<I: Copy + Send, T: Send, const N: usize>(
    items: [I; N],
    f: impl Fn(I) -> T + Sync,
) -> [T; N] {
    std::thread::scope(|s| {
        let f = &f;
        let rest: Vec<_> = items[1..].iter().map(|&i| s.spawn(move || f(i))).collect();
        let first = f(items[0]);
        let mut out = Vec::with_capacity(N);
        out.push(first);
        for h in rest {
            out.push(h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)));
        }
        out.try_into()
            .unwrap_or_else(|_| unreachable!("one result per item"))
    })
}
