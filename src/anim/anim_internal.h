/* Internals shared by the src/anim files (not part of the module's API). */
#ifndef MT_ANIM_ANIM_INTERNAL_H
#define MT_ANIM_ANIM_INTERNAL_H

#include "anim/anim.h"

/* anim_reduce_transform that also hands back the per-frame TRS it reduced
 * (`trs`: frame count entries, quaternion signs continuous), which the
 * exporter writes at the key frames. On failure *out is left for the caller
 * to free. */
int anim__reduce_transform_trs(const anim_store_t *s, double tolerance, anim_keys_t *out, anim_trs_t *trs,
                               anim_progress_fn progress, void *user);

#endif
