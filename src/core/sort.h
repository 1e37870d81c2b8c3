/* Comparators for qsort/bsearch over plain arrays, defined once (sort.c). */
#ifndef MT_CORE_SORT_H
#define MT_CORE_SORT_H

#include <stdint.h>

/* Ascending order of the pointed-to values; thread-safe. */
int sort_cmp_u32(const void *a, const void *b);
int sort_cmp_u64(const void *a, const void *b);
/* Doubles: NaN compares equal to everything (callers sort finite values). */
int sort_cmp_double(const void *a, const void *b);

/* Sorts a[0..n) ascending and drops repeats; returns the new count. */
uint32_t sort_unique_u32(uint32_t *a, uint32_t n);

/* Position of `v` in the ascending run a[lo..hi) (a sorted CSR row: a[off[i]..off[i+1])),
 * or UINT32_MAX when it is not there. Inline: the binds call it once per
 * face corner (a call per lookup was a few percent of arap-reach's bind). */
static inline uint32_t sort_find_u32(const uint32_t *a, uint32_t lo, uint32_t hi, uint32_t v)
{
    uint32_t end = hi;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (a[mid] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < end && a[lo] == v ? lo : UINT32_MAX;
}

#endif
