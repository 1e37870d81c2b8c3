/* Fixtures of tests/test_volume.c: closed meshes, ROIs cut from them, binding and checking volume correction. */
#ifndef MT_TESTS_VOLUME_FIXTURES_H
#define MT_TESTS_VOLUME_FIXTURES_H

#include "mesh/mesh.h"
#include "solver/roi.h"
#include "solver/volume.h"

#include <stdint.h>

/* The target of DESIGN §4. */
#define VOLUME_TOL 1e-6

typedef struct fixture {
    mesh_t m;
    mesh_topology_t t;
    volume_mesh_t *vm;
} fixture_t;

typedef struct test_roi {
    uint32_t n, handle_count;
    uint32_t *welded, *off, *nbr, *handle_of, *part;
    float *rest;
    uint8_t *role;
    mt_solver_roi_t view;
} test_roi_t;

/* Fails the test unless |got - want| <= rel x |want| (x 1 for want = 0). */
void assert_close(double got, double want, double rel, const char *what);
void fixture_from_mesh(fixture_t *f);
void fixture_free(fixture_t *f);
void uv_sphere(mesh_t *m, uint32_t vbase, uint32_t fbase, uint32_t rings, uint32_t segs,
               float rad, const float c[3]);
uint32_t uv_vertices(uint32_t rings, uint32_t segs);
uint32_t uv_faces(uint32_t rings, uint32_t segs);
void fixture_sphere(fixture_t *f, uint32_t rings, uint32_t segs);
void test_roi_free(test_roi_t *r);
void roi_from_flags(test_roi_t *r, const fixture_t *f, const uint8_t *moving,
                    const uint8_t *handle);
double *distances(const fixture_t *f, uint32_t seed);
void roi_ball(test_roi_t *r, const fixture_t *f, uint32_t seed, double radius,
              double handle_radius);
void ball_radii(const fixture_t *f, uint32_t seed, double frac, double hfrac, double *radius,
                double *hradius);
volume_state_t *bind_ok(const fixture_t *f, const test_roi_t *r, const uint32_t *part);
float *deform(const test_roi_t *r, const float seed[3], const float t[3], float k);
double assembled_volume(const fixture_t *f, const test_roi_t *const *rois,
                        const float *const *pos, uint32_t count);
double one_volume(const fixture_t *f, const test_roi_t *r, const float *pos);
double check_correction(const fixture_t *f, const test_roi_t *r, const uint32_t *part,
                        const float *vp, double min_change, const char *what);
const float *welded_pos(const fixture_t *f, uint32_t w);

#endif
