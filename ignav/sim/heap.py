"""A binary min-heap of (float key, int value) in two preallocated arrays, for numba search loops.

`size` is passed in and returned (numba functions cannot mutate a Python int); the caller sizes the
arrays for the most pushes it can make, and `heap_push` drops a push beyond that capacity.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, inline="always")
def heap_push(keys, values, size, key, value):
    """Push (key, value); returns the new size."""
    if size >= keys.shape[0]:
        return size
    k = size
    while k > 0:  # sift up
        parent = (k - 1) // 2
        if keys[parent] <= key:
            break
        keys[k], values[k] = keys[parent], values[parent]
        k = parent
    keys[k], values[k] = key, value
    return size + 1


@numba.njit(cache=True, inline="always")
def heap_pop(keys, values, size):
    """Pop the smallest key: (key, value, new size); size must be > 0."""
    key, value = keys[0], values[0]
    size -= 1
    if size > 0:  # sift the last element down from the root
        last_key, last_value = keys[size], values[size]
        k = 0
        while True:
            c = 2 * k + 1
            if c >= size:
                break
            if c + 1 < size and keys[c + 1] < keys[c]:
                c += 1
            if keys[c] >= last_key:
                break
            keys[k], values[k] = keys[c], values[c]
            k = c
        keys[k], values[k] = last_key, last_value
    return key, value, size
