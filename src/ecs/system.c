/* ECS systems: registration into ordered phases and the per-frame ecs_progress loop. */
#include "ecs/ecs_private.h"

#include "core/log.h"

#include <stdio.h>
#include <string.h>

static const char *const phase_names[ECS_PHASE_COUNT] = {
    [ECS_PHASE_INPUT] = "input",
    [ECS_PHASE_CONTROLS] = "controls",
    [ECS_PHASE_TOUCH] = "touch",
    [ECS_PHASE_PLACEMENT] = "placement",
    [ECS_PHASE_ROI_BIND] = "roi_bind",
    [ECS_PHASE_SOLVE] = "solve",
    [ECS_PHASE_VOLUME] = "volume",
    [ECS_PHASE_ANIMATION] = "animation",
    [ECS_PHASE_RENDER] = "render",
};

const char *ecs_phase_name(ecs_phase_t phase)
{
    return (unsigned)phase < ECS_PHASE_COUNT ? phase_names[phase] : "?";
}

int ecs_system_register(ecs_world_t *w, const ecs_system_desc_t *desc, ecs_system_t *out)
{
    if (!w)
        return MT_ERR_INVALID;
    if (out)
        *out = (ecs_system_t){0};
    if (!desc)
        return ecs__fail(w, MT_ERR_INVALID, "ecs_system_register: `desc` is NULL");
    if (!desc->name || !desc->name[0])
        return ecs__fail(w, MT_ERR_INVALID, "ecs_system_register: ecs_system_desc_t.name is empty");
    if (strlen(desc->name) >= ECS_NAME_MAX)
        return ecs__fail(
            w, MT_ERR_INVALID,
            "ecs_system_register: ecs_system_desc_t.name \"%.40s...\" is longer than %u bytes",
            desc->name, ECS_NAME_MAX - 1);
    if (!desc->fn)
        return ecs__fail(w, MT_ERR_INVALID,
                         "ecs_system_register: system \"%s\": ecs_system_desc_t.fn is NULL",
                         desc->name);
    if ((unsigned)desc->phase >= ECS_PHASE_COUNT)
        return ecs__fail(
            w, MT_ERR_INVALID,
            "ecs_system_register: system \"%s\": ecs_system_desc_t.phase = %d is not an"
            " ecs_phase_t (0..%d)",
            desc->name, (int)desc->phase, ECS_PHASE_COUNT - 1);
    for (uint32_t i = 0; i < w->n_systems; i++)
        if (strcmp(w->systems[i].name, desc->name) == 0)
            return ecs__fail(w, MT_ERR_INVALID,
                             "ecs_system_register: system \"%s\" is already registered",
                             desc->name);
    if (w->n_systems == w->max_systems)
        return ecs__fail(w, MT_ERR_LIMIT,
                         "ecs_system_register: \"%s\": all %u system slots are in use"
                         " (raise ecs_world_desc_t.max_systems)",
                         desc->name, w->max_systems);

    ecs__system_t *s = &w->systems[w->n_systems];
    snprintf(s->name, sizeof s->name, "%s", desc->name);
    s->phase = desc->phase;
    s->fn = desc->fn;
    s->user = desc->user;
    s->enabled = true;
    w->n_systems++;
    if (out)
        *out = (ecs_system_t){w->n_systems};
    ecs__ok(w);
    return 0;
}

int ecs_system_set_enabled(ecs_world_t *w, ecs_system_t s, bool enabled)
{
    if (!w)
        return MT_ERR_INVALID;
    if (s.id < 1 || s.id > w->n_systems)
        return ecs__fail(w, MT_ERR_INVALID,
                         "ecs_system_set_enabled: system id %u is not registered (%u are)", s.id,
                         w->n_systems);
    w->systems[s.id - 1].enabled = enabled;
    ecs__ok(w);
    return 0;
}

int ecs_progress(ecs_world_t *w, double dt)
{
    if (!w)
        return MT_ERR_INVALID;
    if (w->progressing)
        return ecs__fail(w, MT_ERR_BUSY, "ecs_progress: called from inside a system");
    if (w->defer_depth)
        return ecs__fail(
            w, MT_ERR_BUSY,
            "ecs_progress: the world is deferred (an iteration or ecs_defer_begin is open)");
    w->progressing = true;

    int result = 0;
    char why[sizeof w->diag.msg] = "";
    /* Systems registered during this frame wait for the next one. */
    uint32_t n = w->n_systems;
    /* O(phases × systems) per frame: both are small and fixed, and it keeps
     * registration order without a sorted copy. */
    for (int phase = 0; phase < ECS_PHASE_COUNT; phase++) {
        for (uint32_t i = 0; i < n; i++) {
            ecs__system_t *s = &w->systems[i];
            if ((int)s->phase != phase || !s->enabled)
                continue;
            s->fn(w, s->user, dt);
            if (w->defer_depth) {
                /* The iterator that held the deferral is gone with the
                 * system's stack; close it here so the world stays usable. */
                MT_WARN("ecs",
                        "system \"%s\" (%s) returned with the world still deferred; closing it",
                        s->name, ecs_phase_name(s->phase));
                if (!result) {
                    result = MT_ERR_USAGE;
                    snprintf(
                        why, sizeof why,
                        "ecs_progress: system \"%s\" returned with an iteration or ecs_defer_begin"
                        " still open (call ecs_iter_fini after break)",
                        s->name);
                }
                w->defer_depth = 0;
            }
            int err = ecs__flush(w);
            if (err && !result) {
                result = err;
                snprintf(why, sizeof why, "ecs_progress: after system \"%s\": %.400s", s->name,
                         w->diag.msg);
            }
        }
    }
    w->frame++;
    w->progressing = false;
    if (result)
        return ecs__fail(w, result, "%s", why);
    ecs__ok(w);
    return 0;
}
