/* Hand-made grids with hand-assigned parts for the ROI tests (test_roi, test_roi_ball). */
#ifndef MT_TESTS_ROI_FIXTURES_H
#define MT_TESTS_ROI_FIXTURES_H

#include "core/error.h"
#include "mesh/mesh.h"
#include "mesh/partition.h"
#include "solver/roi.h"

#include <stdbool.h>
#include <stdint.h>

typedef struct fixture {
    mesh_t m;
    mesh_topology_t t;
    partition_result_t p; /* hand-made parts (welded ids) */
    uint32_t nx, ny;      /* grid size in quads (first grid) */
} fixture_t;

uint32_t vid(const fixture_t *f, uint32_t i, uint32_t j);
void set_parts(fixture_t *f, const uint32_t *part_of_welded, uint32_t part_count);
void strip3_spaced(fixture_t *f, float sy);
void strip3(fixture_t *f);
void fixture_free(fixture_t *f);
int build(const fixture_t *f, bool with_parts, const roi_handle_t *h, uint32_t hc,
          roi_set_t *s, mt_diag_t *d);
bool contains(const uint32_t *a, uint32_t n, uint32_t x);
void check_invariants(const fixture_t *f, const roi_set_t *s);
uint32_t columns(const fixture_t *f, uint32_t i0, uint32_t i1, uint32_t *out);

#endif
