/* morphtable command-line entry: dispatches to the batch tools or runs the app (DESIGN §8). */
#include "app.h"
#include "cli.h"
#include "cmd_export.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: morphtable [MODEL...] [--headless] [--capture DIR] [--size WxH] [--frames N]\n"
    "                  [--parts K] [--device NAME] [--validation]\n"
    "                  [--touch-device PATH] [--touch-calibration A,B,C,D,E,F] [--touch-rotation R]\n"
    "       morphtable [MODEL] --headless --replay SCRIPT [--capture DIR] [--report FILE]\n"
    "       morphtable info MODEL [--json]\n"
    "       morphtable partition MODEL [--k K | --all] [--json FILE] [--png FILE]\n"
    "       morphtable deform MODEL --handle V:DX,DY,DZ [--handle ...] [--k K] [--solver NAME]\n"
    "                         [--solver-plugin PATH] [--out FILE] [--json FILE]\n"
    "       morphtable export RECORDING --model MODEL --out FILE.glb [--tolerance T] [--json]\n"
    "       morphtable bench partition|deform|volume|frame|export [--json] [--runs N]\n"
    "\n"
    "  MODEL            OBJ, OFF, PLY, STL, glTF (.gltf/.glb); default: the embedded Spot model;\n"
    "                   several: the Next model control goes through them\n"
    "  --headless       render offscreen (automatic when there is no display) and write PNGs\n"
    "  --capture DIR    where headless frames go (default: ./" APP_DEFAULT_CAPTURE_DIR ")\n"
    "  --size WxH       framebuffer size (default 1280x800)\n"
    "  --frames N       frames of the headless turntable (default 12); in a window,\n"
    "                   quit after N frames (default: run until closed)\n"
    "  --parts K        show the salient parts for k = 5..9\n"
    "  --device NAME    force a Vulkan device: part of its name, its index, 'gpu' or 'cpu'\n"
    "                   (also MORPHTABLE_DEVICE)\n"
    "  --validation     enable the Khronos validation layer (also MORPHTABLE_VALIDATION=1)\n"
    "  --replay SCRIPT  drive the app by a replay script (docs/replay-format.md), headless,\n"
    "                   60 Hz fixed step; `capture FILE` lines write DIR/FILE\n"
    "  --report FILE    with --replay: the state at the end as JSON\n"
    "  --touch-device PATH  touch screen from this evdev node (e.g. /dev/input/event5);\n"
    "                   default: every touch device of the udev seat 'seat0'. Without access\n"
    "                   (the 'input' group) or a touch device, the mouse still works\n"
    "  --touch-calibration A,B,C,D,E,F  touch calibration, x' = A*x + B*y + C, y' = D*x + E*y + F\n"
    "                   on [0,1] coordinates (libinput's matrix; default: the device's own)\n"
    "  --touch-rotation R  the picture's clockwise rotation on the panel: 0, 90, 180, 270\n"
    "                   (as xrandr --rotate normal/right/inverted/left)\n"
    "\n"
    "In the window everything is on the control bar (touch or mouse; Ctrl+click holds a\n"
    "second finger). Keys: A Animation, V volume, P parts, 5-9 k, R reset, N pin,\n"
    "W widget, Esc quit.\n"
    "Not built yet, exiting with status 2: --kiosk.\n";

/* Flags taking a value, so "--capture DIR" is not mistaken for MODEL. */
static const char *need_value(int argc, char **argv, int *i)
{
    if (*i + 1 >= argc || (argv[*i + 1][0] == '-' && argv[*i + 1][1])) {
        cli_fail(MT_EXIT_USAGE, "option '%s' needs a value (see --help)", argv[*i]);
        return NULL;
    }
    return argv[++*i];
}

/* "a,b,c,d,e,f": exactly six finite numbers (a float each), nothing else. */
static bool parse_calibration(const char *s, float out[6])
{
    for (int i = 0; i < 6; i++) {
        char *end;
        errno = 0;
        double v = strtod(s, &end);
        if (end == s || errno == ERANGE || !isfinite(v) || !isfinite((float)v))
            return false;
        out[i] = (float)v;
        if (*end != (i < 5 ? ',' : '\0'))
            return false;
        s = end + 1;
    }
    return true;
}

static int run_app(int argc, char **argv)
{
    app_options_t o = {0};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            fputs(usage, stdout);
            return MT_EXIT_OK;
        } else if (!strcmp(a, "--version")) {
            printf("morphtable %s\n", MT_VERSION);
            return MT_EXIT_OK;
        } else if (!strcmp(a, "--headless")) {
            o.headless = true;
        } else if (!strcmp(a, "--validation")) {
            o.validation = true;
        } else if (!strcmp(a, "--capture")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            o.capture_dir = v;
        } else if (!strcmp(a, "--size")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            if (!cli_parse_size(v, &o.width, &o.height))
                return cli_fail(MT_EXIT_USAGE, "--size '%s': expected WxH, e.g. 1280x800 (1..16384)", v);
        } else if (!strcmp(a, "--frames")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            if (!cli_parse_u32(v, 1, 100000, &o.frames))
                return cli_fail(MT_EXIT_USAGE, "--frames '%s': expected a whole number 1..100000", v);
        } else if (!strcmp(a, "--parts")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            if (!cli_parse_u32(v, 5, 9, &o.parts_k))
                return cli_fail(MT_EXIT_USAGE, "--parts '%s': expected k in 5..9", v);
        } else if (!strcmp(a, "--device")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            o.device = v;
        } else if (!strcmp(a, "--replay")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            o.replay_path = v;
        } else if (!strcmp(a, "--report")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            o.report_path = v;
        } else if (!strcmp(a, "--touch-device")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            o.touch_device = v;
        } else if (!strcmp(a, "--touch-calibration")) {
            /* Not need_value: a matrix may start with a minus sign. */
            if (i + 1 >= argc)
                return cli_fail(MT_EXIT_USAGE, "option '%s' needs a value (see --help)", a);
            v = argv[++i];
            if (!parse_calibration(v, o.touch_calibration))
                return cli_fail(MT_EXIT_USAGE,
                                "--touch-calibration '%s': expected six finite numbers a,b,c,d,e,f (e.g. 1,0,0,0,1,0)", v);
            o.have_touch_calibration = true;
        } else if (!strcmp(a, "--touch-rotation")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            if (!cli_parse_u32(v, 0, 270, &o.touch_rotation) || o.touch_rotation % 90)
                return cli_fail(MT_EXIT_USAGE, "--touch-rotation '%s': expected 0, 90, 180 or 270", v);
        } else if (!strcmp(a, "--kiosk") || !strcmp(a, "--config")) {
            return cli_fail(MT_EXIT_USAGE, "option '%s' is not available in this build yet", a);
        } else if (a[0] == '-' && a[1]) {
            return cli_fail(MT_EXIT_USAGE, "unknown option '%s' (see --help)", a);
        } else if (o.model_count >= APP_MAX_MODELS) {
            return cli_fail(MT_EXIT_USAGE, "more than %d MODELs given", APP_MAX_MODELS);
        } else {
            if (!o.model_path)
                o.model_path = a;
            o.model_paths[o.model_count++] = a;
        }
    }
    if (o.report_path && !o.replay_path)
        return cli_fail(MT_EXIT_USAGE, "--report needs --replay SCRIPT");
    return app_run(&o);
}

int main(int argc, char **argv)
{
    if (argc >= 2) {
        const char *sub = argv[1];
        if (!strcmp(sub, "info"))
            return cmd_info(argc - 1, argv + 1);
        if (!strcmp(sub, "partition"))
            return cmd_partition(argc - 1, argv + 1);
        if (!strcmp(sub, "bench"))
            return cmd_bench(argc - 1, argv + 1);
        if (!strcmp(sub, "deform"))
            return cmd_deform(argc - 1, argv + 1);
        if (!strcmp(sub, "export"))
            return cmd_export(argc - 1, argv + 1);
    }
    return run_app(argc, argv);
}
