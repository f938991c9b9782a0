//! libstdc++'s `std::sort`, step by step: introsort (median-of-three quicksort down to 16
//! elements, heap sort past a depth limit of `2 * floor(log2 n)`) and a final insertion sort.
//! `std::sort` is not stable: elements that compare equal end in an order only this exact
//! algorithm reproduces. FCPP's escape search sorts its open list with it and takes the last
//! element, so covtune sorts that list the same way (GCC's libstdc++, as upstream is built).

/// Below this many elements a partition is left to the final insertion sort
/// (`_S_threshold`).
const THRESHOLD: usize = 16;

/// Sorts `v` as `std::sort(v.begin(), v.end(), less)` does.
pub(crate) fn sort<T: Copy>(v: &mut [T], less: impl Fn(&T, &T) -> bool) {
    let n = v.len();
    if n > 0 {
        introsort_loop(v, 0, n, 2 * floor_log2(n), &less);
        final_insertion_sort(v, 0, n, &less);
    }
}

/// `std::__lg`: the index of the highest set bit.
fn floor_log2(n: usize) -> usize {
    (usize::BITS - 1 - n.leading_zeros()) as usize
}

fn introsort_loop<T: Copy>(
    v: &mut [T],
    first: usize,
    mut last: usize,
    mut depth_limit: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    while last - first > THRESHOLD {
        if depth_limit == 0 {
            partial_sort(v, first, last, last, less);
            return;
        }
        depth_limit -= 1;
        let cut = unguarded_partition_pivot(v, first, last, less);
        introsort_loop(v, cut, last, depth_limit, less);
        last = cut;
    }
}

fn unguarded_partition_pivot<T: Copy>(
    v: &mut [T],
    first: usize,
    last: usize,
    less: &impl Fn(&T, &T) -> bool,
) -> usize {
    let mid = first + (last - first) / 2;
    move_median_to_first(v, first, first + 1, mid, last - 1, less);
    unguarded_partition(v, first + 1, last, first, less)
}

/// Swaps the median of `v[a]`, `v[b]`, `v[c]` into `v[result]`.
fn move_median_to_first<T: Copy>(
    v: &mut [T],
    result: usize,
    a: usize,
    b: usize,
    c: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    let median = if less(&v[a], &v[b]) {
        if less(&v[b], &v[c]) {
            b
        } else if less(&v[a], &v[c]) {
            c
        } else {
            a
        }
    } else if less(&v[a], &v[c]) {
        a
    } else if less(&v[b], &v[c]) {
        c
    } else {
        b
    };
    v.swap(result, median);
}

fn unguarded_partition<T: Copy>(
    v: &mut [T],
    mut first: usize,
    mut last: usize,
    pivot: usize,
    less: &impl Fn(&T, &T) -> bool,
) -> usize {
    loop {
        while less(&v[first], &v[pivot]) {
            first += 1;
        }
        last -= 1;
        while less(&v[pivot], &v[last]) {
            last -= 1;
        }
        if first >= last {
            return first;
        }
        v.swap(first, last);
        first += 1;
    }
}

fn final_insertion_sort<T: Copy>(
    v: &mut [T],
    first: usize,
    last: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    if last - first > THRESHOLD {
        insertion_sort(v, first, first + THRESHOLD, less);
        for i in first + THRESHOLD..last {
            unguarded_linear_insert(v, i, less);
        }
    } else {
        insertion_sort(v, first, last, less);
    }
}

fn insertion_sort<T: Copy>(v: &mut [T], first: usize, last: usize, less: &impl Fn(&T, &T) -> bool) {
    if first == last {
        return;
    }
    for i in first + 1..last {
        if less(&v[i], &v[first]) {
            let value = v[i];
            v.copy_within(first..i, first + 1);
            v[first] = value;
        } else {
            unguarded_linear_insert(v, i, less);
        }
    }
}

/// Moves `v[last]` down to its place. Callers guarantee an element before it that is not
/// greater, so the scan stops before the start of the slice.
fn unguarded_linear_insert<T: Copy>(v: &mut [T], mut last: usize, less: &impl Fn(&T, &T) -> bool) {
    let value = v[last];
    let mut next = last - 1;
    while less(&value, &v[next]) {
        v[last] = v[next];
        last = next;
        next -= 1;
    }
    v[last] = value;
}

fn partial_sort<T: Copy>(
    v: &mut [T],
    first: usize,
    middle: usize,
    last: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    make_heap(v, first, middle, less);
    for i in middle..last {
        if less(&v[i], &v[first]) {
            pop_heap(v, first, middle, i, less);
        }
    }
    let mut end = middle;
    while end - first > 1 {
        end -= 1;
        pop_heap(v, first, end, end, less);
    }
}

fn make_heap<T: Copy>(v: &mut [T], first: usize, last: usize, less: &impl Fn(&T, &T) -> bool) {
    let len = last - first;
    if len < 2 {
        return;
    }
    let mut parent = (len - 2) / 2;
    loop {
        let value = v[first + parent];
        adjust_heap(v, first, parent, len, value, less);
        if parent == 0 {
            return;
        }
        parent -= 1;
    }
}

fn pop_heap<T: Copy>(
    v: &mut [T],
    first: usize,
    last: usize,
    result: usize,
    less: &impl Fn(&T, &T) -> bool,
) {
    let value = v[result];
    v[result] = v[first];
    adjust_heap(v, first, 0, last - first, value, less);
}

fn adjust_heap<T: Copy>(
    v: &mut [T],
    first: usize,
    mut hole: usize,
    len: usize,
    value: T,
    less: &impl Fn(&T, &T) -> bool,
) {
    let top = hole;
    let mut second = hole;
    while second < (len - 1) / 2 {
        second = 2 * (second + 1);
        if less(&v[first + second], &v[first + second - 1]) {
            second -= 1;
        }
        v[first + hole] = v[first + second];
        hole = second;
    }
    if len.is_multiple_of(2) && second == (len - 2) / 2 {
        second = 2 * (second + 1);
        v[first + hole] = v[first + second - 1];
        hole = second - 1;
    }
    push_heap(v, first, hole, top, value, less);
}

/// `(hole - 1) / 2` in signed arithmetic: 0 for the root.
fn heap_parent(hole: usize) -> usize {
    hole.saturating_sub(1) / 2
}

fn push_heap<T: Copy>(
    v: &mut [T],
    first: usize,
    mut hole: usize,
    top: usize,
    value: T,
    less: &impl Fn(&T, &T) -> bool,
) {
    let mut parent = heap_parent(hole);
    while hole > top && less(&v[first + parent], &value) {
        v[first + hole] = v[first + parent];
        hole = parent;
        parent = heap_parent(hole);
    }
    v[first + hole] = value;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sorts (key, id) pairs by descending key, as FCPP's comparator does, and returns the ids.
    fn ids_after_sort(keys: &[i32]) -> Vec<usize> {
        let mut v: Vec<(i32, usize)> = keys.iter().copied().zip(0..).collect();
        sort(&mut v, |a, b| a.0 > b.0);
        v.iter().map(|&(_, id)| id).collect()
    }

    #[test]
    fn sorts_like_any_sort() {
        let mut state = 12345u64;
        for n in [0, 1, 2, 15, 16, 17, 40, 333] {
            let mut v: Vec<u64> = (0..n)
                .map(|_| {
                    state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                    state >> 40
                })
                .collect();
            let mut expected = v.clone();
            expected.sort();
            sort(&mut v, |a, b| a < b);
            assert_eq!(v, expected, "n = {n}");
        }
    }

    #[test]
    fn up_to_sixteen_elements_ties_keep_their_order() {
        // Insertion sort only: stable.
        let keys = [3, 1, 3, 2, 3, 1, 2, 2, 3, 1, 1, 3, 2, 1, 3, 2];
        let ids = ids_after_sort(&keys);
        let expected: Vec<usize> = [0, 2, 4, 8, 11, 14, 3, 6, 7, 12, 15, 1, 5, 9, 10, 13].to_vec();
        assert_eq!(ids, expected);
    }

    #[test]
    fn above_sixteen_elements_ties_end_where_libstdcxx_puts_them() {
        // The orders g++ 12's libstdc++ std::sort gives for these inputs (descending key,
        // ties by id, compiled and run on this machine; the algorithm has not changed since
        // GCC 4.x). A stable sort would give each tie group in increasing id.
        let keys: Vec<i32> = (0..20).map(|i| [5, 3, 5, 4][i % 4]).collect();
        assert_eq!(ids_after_sort(&keys), LIBSTDCXX_20);
        let keys: Vec<i32> = (0..40).map(|i| i * 7 % 5).collect();
        assert_eq!(ids_after_sort(&keys), LIBSTDCXX_40);
    }

    const LIBSTDCXX_20: [usize; 20] = [
        0, 2, 18, 4, 16, 6, 8, 14, 10, 12, 19, 15, 11, 7, 3, 13, 9, 5, 17, 1,
    ];
    const LIBSTDCXX_40: [usize; 40] = [
        17, 2, 37, 22, 7, 32, 27, 12, 9, 24, 14, 29, 19, 34, 4, 39, 21, 1, 26, 31, 36, 16, 11, 6,
        18, 23, 38, 13, 28, 3, 8, 33, 0, 20, 5, 35, 10, 30, 15, 25,
    ];

    #[test]
    fn the_heap_sort_fallback_orders_ties_as_libstdcxx() {
        // std::partial_sort(first, last, last) is the fallback's own code (heap select, sort
        // heap): g++ 12 gives this order for the 20-element input above.
        let mut v: Vec<(i32, usize)> = (0..20).map(|i| ([5, 3, 5, 4][i % 4], i)).collect();
        let n = v.len();
        partial_sort(&mut v, 0, n, n, &|a: &(i32, usize), b: &(i32, usize)| {
            a.0 > b.0
        });
        let ids: Vec<usize> = v.iter().map(|&(_, id)| id).collect();
        assert_eq!(
            ids,
            [
                8, 10, 16, 2, 12, 4, 18, 0, 6, 14, 15, 3, 19, 7, 11, 17, 1, 9, 5, 13
            ]
        );
    }
}
