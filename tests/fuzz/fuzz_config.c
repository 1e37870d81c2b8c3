/* libFuzzer harness for kiosk_config_parse: a valid config or one clean "NAME:LINE: ..." line. */
#include "app/kiosk_config.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    kiosk_config_t c = {0};
    mt_diag_t d;
    memset(&d, 0, sizeof d);
    /* libFuzzer's buffer is exactly `size` bytes, so ASan catches any overread. A base dir
     * exercises the path joining too. */
    int r = kiosk_config_parse((const char *)data, size, "f.ini", "/base", &c, &d);
    if (r == 0) {
        /* Every value the parser accepted is within the documented ranges. */
        if (c.playlist_count > KIOSK_MAX_MODELS || !(c.idle_timeout_s > 0) ||
            c.idle_timeout_s > KIOSK_MAX_IDLE_TIMEOUT_S || c.rotation % 90 || c.rotation > 270 ||
            c.controls & ~kiosk_controls_all() || c.monitor_index > (int32_t)KIOSK_MAX_MONITOR ||
            (c.monitor_index >= 0 && !c.monitor) || (c.touch_device && c.touch_device[0] != '/'))
            __builtin_trap();
        for (uint32_t i = 0; i < c.playlist_count; i++)
            if (!c.playlist[i] || !c.playlist[i][0] || strlen(c.playlist[i]) > KIOSK_PATH_MAX)
                __builtin_trap();
        for (uint32_t i = c.playlist_count; i < KIOSK_MAX_MODELS; i++)
            if (c.playlist[i])
                __builtin_trap();
        for (int i = 0; c.have_calibration && i < 6; i++)
            if (!isfinite(c.calibration[i]))
                __builtin_trap();
    } else if (r > 0 || d.msg[0] == 0 || strchr(d.msg, '\n') || strncmp(d.msg, "f.ini:", 6) != 0) {
        __builtin_trap();
    }
    kiosk_config_free(&c);
    return 0;
}
