/* libFuzzer harness for replay_parse: any input gives a valid script or a clean one-line failure. */
#include "input/replay.h"

#include <stddef.h>
#include <stdint.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Consumes the player's output, checking its invariants. */
static int check_item(void *user, const input_event_t *ev, const replay_cmd_t *cmd)
{
    double *last = user;
    if (!ev && !cmd)
        __builtin_trap();
    if (ev) {
        if (ev->time < *last || ev->slot >= INPUT_MAX_SLOTS || !(ev->x >= 0 && ev->x <= 1) ||
            !(ev->y >= 0 && ev->y <= 1))
            __builtin_trap();
        *last = ev->time;
    }
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    replay_script_t s;
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    /* libFuzzer's buffer is exactly `size` bytes, so ASan catches any overread. */
    int r = replay_parse((const char *)data, size, &s, &d);
    if (r == 0) {
        /* Play it all: times are bounded by the parser, so cap the horizon to keep runs fast. */
        replay_player_t p;
        if (replay_player_init(&p, s.cmds, s.count, 0.25, &d) != 0)
            __builtin_trap();
        /* One step past the last command: that one is due by then. */
        double horizon = (s.count ? s.cmds[s.count - 1].time_ms / 1000.0 : 0) + 0.25;
        if (horizon > 1000)
            horizon = 1000;
        double last = 0;
        if (replay_events_until(&p, horizon, check_item, &last) != 0)
            __builtin_trap();
        if (horizon < 1000 && !replay_player_done(&p))
            __builtin_trap();
        for (size_t i = 1; i < s.count; i++)
            if (s.cmds[i].time_ms < s.cmds[i - 1].time_ms || s.cmds[i].line <= s.cmds[i - 1].line)
                __builtin_trap();
        replay_script_free(&s);
    } else if (r > 0 || d.msg[0] == 0 || strchr(d.msg, '\n') || strncmp(d.msg, "line ", 5) != 0 ||
               s.cmds || s.count) {
        __builtin_trap();
    }
    return 0;
}
