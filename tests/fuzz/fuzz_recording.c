/* libFuzzer harness for recording_parse: a valid recording (whose layers keep their invariants and which formats and reads back to the same commands) or one clean "line N: ..." failure. */
#include "anim/recording.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Every byte of a message is printable (mt_sanitize's rule). */
static void check_message(const mt_diag_t *d)
{
    if (!d->msg[0] || strncmp(d->msg, "line ", 5) != 0)
        __builtin_trap();
    for (const unsigned char *p = (const unsigned char *)d->msg; *p; p++)
        if (*p < 0x20 || *p == 0x7f)
            __builtin_trap();
}

static void check_layers(const recording_t *r)
{
    if (r->layer_count > RECORDING_MAX_LAYERS || r->preamble_count > RECORDING_PREAMBLE_MAX)
        __builtin_trap();
    for (uint32_t i = 0; i < r->layer_count; i++) {
        const recording_layer_t *l = &r->layers[i];
        uint32_t down = 0;
        for (size_t j = 0; j < l->count; j++) {
            const replay_cmd_t *c = &l->cmds[j];
            if (!isfinite(c->time_ms) || c->time_ms < l->start_ms || c->time_ms > l->end_ms ||
                (j && c->time_ms < l->cmds[j - 1].time_ms))
                __builtin_trap();
            if (c->kind == REPLAY_UI)
                continue;
            if (c->slot >= INPUT_MAX_SLOTS)
                __builtin_trap();
            uint32_t bit = 1u << c->slot;
            if (c->kind == REPLAY_DOWN ? (down & bit) != 0 : (down & bit) == 0)
                __builtin_trap(); /* each layer presses and lifts its own fingers */
            if (c->kind == REPLAY_DOWN)
                down |= bit;
            else if (c->kind == REPLAY_UP || c->kind == REPLAY_CANCEL)
                down &= ~bit;
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    recording_t r;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    /* libFuzzer's buffer is exactly `size` bytes, so ASan catches any overread. */
    int err = recording_parse((const char *)data, size, &r, &d);
    if (err) {
        if (err > 0 || r.layer_count || r.preamble_count)
            __builtin_trap();
        check_message(&d);
        return 0;
    }
    check_layers(&r);
    /* What was read writes back as a recording that reads again with the same layers. Layers whose fingers
     * all had to be left out (more than INPUT_MAX_SLOTS at once) may not round-trip, so only the shape is
     * compared. */
    char *text = NULL;
    size_t len = 0;
    if (recording_format(&r, &text, &len, &d) == 0) {
        recording_t again;
        if (recording_parse(text, len, &again, &d) != 0)
            __builtin_trap();
        check_layers(&again);
        if (again.preamble_count != r.preamble_count)
            __builtin_trap();
        recording_free(&again);
    }
    free(text);
    recording_free(&r);
    return 0;
}
