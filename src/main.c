/* morphtable command-line entry: dispatches to the batch tools or runs the app (DESIGN §8). */
#include "app/app.h"
#include "cli/cli.h"
#include "bench/bench.h"
#include "core/log.h"
#include "mesh/partition.h"
#include "app/kiosk_config.h"
#include "solver/registry.h"
#include "ui/ui.h"

#include <errno.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char usage[] =
    "usage: morphtable [MODEL...] [--headless] [--capture DIR] [--size WxH] [--frames N]\n"
    "                  [--parts K|auto] [--up AXIS] [--device NAME] [--validation] [--solver NAME]\n"
    "                  [--solver-plugin PATH]\n"
    "                  [--touch-device PATH] [--touch-calibration A,B,C,D,E,F] [--touch-rotation R]\n"
    "       morphtable --kiosk [--config FILE] [--check] [MODEL...] [options above]\n"
    "       morphtable [MODEL] --headless --replay SCRIPT [--capture DIR] [--report FILE]\n"
    "       morphtable info MODEL [--json]\n"
    "       morphtable partition MODEL [--k K | --all] [--json FILE] [--png FILE]\n"
    "       morphtable deform MODEL --handle V:DX,DY,DZ [--handle ...] [--k K] [--solver NAME]\n"
    "                         [--solver-plugin PATH] [--out FILE] [--json FILE]\n"
    "       morphtable export RECORDING --model MODEL --out FILE.glb [--tolerance T] [--json]\n"
    "       morphtable solvers [--json] [--solver-plugin PATH]\n"
    "       morphtable bench partition|deform|volume|frame|export [--json] [--runs N]\n"
    "\n"
    "  MODEL            OBJ, OFF, PLY, STL, glTF (.gltf/.glb); default: the embedded Spot model;\n"
    "                   several: the Next model control goes through them\n"
    "  --headless       render offscreen (automatic when there is no display) and write PNGs\n"
    "  --capture DIR    where headless frames go (default: ./" APP_DEFAULT_CAPTURE_DIR ")\n"
    "  --size WxH       framebuffer size (default 1280x800)\n"
    "  --frames N       frames of the headless turntable (default 12); in a window,\n"
    "                   quit after N frames (default: run until closed)\n"
    "  --parts K|auto   show the salient parts: the shape's own count (auto, the default\n"
    "                   for grabs) or k = 5..9\n"
    "  --up AXIS        which axis of the model file points up: x, y, z, -x, -y, -z\n"
    "                   (default y; glTF files are +Y up by their specification)\n"
    "  --device NAME    force a Vulkan device: part of its name, its index, 'gpu' or 'cpu'\n"
    "                   (also MORPHTABLE_DEVICE)\n"
    "  --validation     enable the Khronos validation layer (also MORPHTABLE_VALIDATION=1)\n"
    "  --solver NAME    the deformation solver: arap-reach (default: ARAP with soft, reach-limited\n"
    "                   handles that keep a part's shape and volume under any drag, docs/deformation.md),\n"
    "                   laplacian (the thesis' method), laplacian-rot (its rotation fix-up variant),\n"
    "                   arap (hard constraints), a --solver-plugin's or an installed plugin's\n"
    "                   (`morphtable solvers` lists them)\n"
    "  --solver-plugin PATH  load a solver mod (docs/solver-mods.md); without --solver, its\n"
    "                   solver is used. Repeatable\n"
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
    "  --kiosk          exhibition mode: fullscreen, no cursor, nothing a visitor can close;\n"
    "                   playlist, idle timeout, touch, controls and solver from the config\n"
    "                   (--solver/--solver-plugin replace the config's solver keys)\n"
    "  --config FILE    the kiosk config (docs/kiosk.md); default: the first of\n"
    "                   $XDG_CONFIG_HOME/morphtable/kiosk.ini, " KIOSK_SYSTEM_CONFIG ",\n"
    "                   else built-in defaults. A bad file: one line naming FILE:LINE, status 1\n"
    "  --check          with --kiosk: validate the config, print what it sets, exit\n"
    "\n"
    "In the window everything is on the control bar (touch or mouse; Ctrl+click holds a\n"
    "second finger). Keys: A Animation, V volume, P parts, 5-9 k, M plain model, R reset,\n"
    "N pin, W widget, Esc quit (not in kiosk mode).\n";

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

/* One line per setting, for `--kiosk --check`. */
static void print_kiosk(const kiosk_config_t *c, const mt_solver_vtable_t *solver, bool solver_from_command_line)
{
    char safe[KIOSK_PATH_MAX * 4 + 1]; /* file names as the terminal may show them (cli_safe) */
    printf("config: %s\n", c->path ? cli_safe(c->path, safe, sizeof safe) : "(none found: built-in defaults)");
    printf("playlist: %u model%s\n", c->playlist_count, c->playlist_count == 1 ? "" : "s");
    for (uint32_t i = 0; i < c->playlist_count; i++)
        printf("  %s (up %s)\n", cli_safe(c->playlist[i], safe, sizeof safe), mesh_up_name(c->playlist_up[i]));
    if (!c->playlist_count)
        printf("  (the embedded default model)\n");
    printf("idle_timeout: %g s\n", c->idle_timeout_s);
    printf("touch_device: %s\n", c->touch_device ? cli_safe(c->touch_device, safe, sizeof safe)
                                                 : "(every touch device of seat0)");
    if (c->have_calibration)
        printf("calibration: %g %g %g %g %g %g\n", c->calibration[0], c->calibration[1], c->calibration[2],
               c->calibration[3], c->calibration[4], c->calibration[5]);
    else
        printf("calibration: (the device's own)\n");
    printf("rotation: %u\n", c->rotation);
    printf("controls:");
    for (int i = 0; i < UI_CONTROL_COUNT; i++)
        if (c->controls & (1u << i))
            printf(" %s", ui_control_name((ui_control_t)i));
    printf("%s\n", c->controls ? "" : " (none)");
    const char *from = solver_plugin_path(solver);
    if (from)
        printf("solver: %s (plugin %s, solver ABI %u)\n", solver->name, cli_safe(from, safe, sizeof safe),
               solver->abi_version);
    else
        printf("solver: %s (built-in)\n", solver->name);
    printf("solver_plugin: %s%s\n", c->solver_plugin ? cli_safe(c->solver_plugin, safe, sizeof safe) : "(none)",
           solver_from_command_line && (c->solver || c->solver_plugin) ? " (the command line's solver replaces the file's)"
                                                                       : "");
    printf("attract: %s\n", c->attract ? cli_safe(c->attract, safe, sizeof safe) : "(the shipped attract loop)");
    printf("monitor: %s\n", c->monitor ? cli_safe(c->monitor, safe, sizeof safe) : "(the primary)");
}

/* Fills the kiosk fields of `o` from `c`; what the command line set stays. */
static void apply_kiosk(app_options_t *o, const kiosk_config_t *c, bool have_rotation)
{
    if (!o->model_count && c->playlist_count) {
        for (uint32_t i = 0; i < c->playlist_count; i++) {
            o->model_paths[i] = c->playlist[i];
            o->model_ups[i] = c->playlist_up[i];
        }
        o->model_count = c->playlist_count;
        o->model_path = c->playlist[0];
        o->have_model_ups = true;
    }
    if (!o->touch_device)
        o->touch_device = c->touch_device;
    if (!o->have_touch_calibration && c->have_calibration) {
        memcpy(o->touch_calibration, c->calibration, sizeof o->touch_calibration);
        o->have_touch_calibration = true;
    }
    if (!have_rotation)
        o->touch_rotation = c->rotation;
    o->kiosk_idle_timeout_s = c->idle_timeout_s;
    o->kiosk_controls = c->controls;
    o->kiosk_attract = c->attract;
    o->kiosk_monitor = c->monitor;
    o->kiosk_monitor_index = c->monitor_index;
}

static int run_app(int argc, char **argv)
{
    _Static_assert(KIOSK_MAX_MODELS == APP_MAX_MODELS, "a playlist fills model_paths");
    app_options_t o = {0};
    const char *config_path = NULL;
    bool check = false, have_rotation = false, solver_on_command_line = false;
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
            if (!strcmp(v, "auto"))
                o.parts_k = PARTITION_K_AUTO;
            else if (!cli_parse_u32(v, 5, 9, &o.parts_k))
                return cli_fail(MT_EXIT_USAGE, "--parts '%s': expected auto or k in 5..9", v);
            o.parts_show = true;
        } else if (!strcmp(a, "--up")) {
            /* Not need_value: "-z" is a value here, not an option. */
            mesh_up_t up;
            if (i + 1 >= argc || mesh_up_parse(argv[i + 1], &up) != 0)
                return cli_fail(MT_EXIT_USAGE, "--up '%s': expected x, y, z, -x, -y or -z",
                                i + 1 < argc ? argv[i + 1] : "");
            o.up = up;
            i++;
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
            have_rotation = true;
        } else if (!strcmp(a, "--kiosk")) {
            o.kiosk = true;
        } else if (!strcmp(a, "--config")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            config_path = v;
        } else if (!strcmp(a, "--check")) {
            check = true;
        } else if (!strcmp(a, "--solver")) {
            if (!(v = need_value(argc, argv, &i)))
                return MT_EXIT_USAGE;
            o.solver = v;
            solver_on_command_line = true;
        } else if (!strcmp(a, "--solver-plugin")) {
            if (!need_value(argc, argv, &i))
                return MT_EXIT_USAGE;
            solver_on_command_line = true; /* loaded by cli_select_solver, in order */
        } else if (!strncmp(a, "--solver-plugin=", 16)) {
            solver_on_command_line = true;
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
    if ((config_path || check) && !o.kiosk)
        return cli_fail(MT_EXIT_USAGE, "%s needs --kiosk", config_path ? "--config" : "--check");
    /* The solver is settled before anything starts: an unknown name or a
     * plugin that does not load is one line and an exit status, not a
     * half-started app. Plugins stay loaded until the app is done. */
    const mt_solver_vtable_t *solver = NULL;
    if (!o.kiosk || solver_on_command_line) {
        int status = cli_select_solver(argc, argv, o.solver, NULL, &solver);
        if (status != MT_EXIT_OK) {
            solver_unload_all();
            return status;
        }
        o.solver = solver->name;
    }
    if (!o.kiosk) {
        int status = app_run(&o);
        solver_unload_all();
        return status;
    }

    /* Kiosk: the config is loaded and validated before anything else starts,
     * so a broken file is one line in the journal, not a half-started kiosk. */
    kiosk_config_t kc = {0};
    mt_diag_t d = {{0}};
    int err = config_path ? kiosk_config_load(config_path, &kc, &d) : kiosk_config_load_default(&kc, &d);
    if (!err && !solver && !(err = kiosk_config_select_solver(&kc, &solver, &d)))
        o.solver = solver->name;
    if (err) {
        kiosk_config_free(&kc);
        solver_unload_all();
        return cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    }
    apply_kiosk(&o, &kc, have_rotation);
    if (kc.path)
        MT_INFO("kiosk", "config %s: %u model(s), idle %g s, solver %s", kc.path, kc.playlist_count,
                kc.idle_timeout_s, solver->name);
    else
        MT_INFO("kiosk", "no config file (see --help): built-in defaults");
    int status;
    if (check && kiosk_config_check(&kc, &d)) {
        status = cli_fail(MT_EXIT_INPUT, "%s", d.msg);
    } else if (check) {
        print_kiosk(&kc, solver, solver_on_command_line);
        status = MT_EXIT_OK;
    } else {
        status = app_run(&o);
    }
    kiosk_config_free(&kc);
    solver_unload_all();
    return status;
}

/* Freed memory stays in the heap for the next bind. A bind allocates and
 * touches about 15 MB at ROI 10k (the factor, the rotation maps, the volume
 * term), and binds follow one another (prebinding every part, a grab's ROI,
 * the re-prebind after it). glibc maps blocks over 128 KB fresh and hands
 * the heap's top back to the kernel above 128 KB, so each bind paid ~3,200
 * page faults (a fifth of the CPU samples of repeated arap-reach binds at
 * ROI 10k were the kernel clearing pages; 2% with these thresholds);
 * fixed thresholds keep blocks up to 32 MB in the heap and up to 64 MB of
 * free top. The peak resident size barely moves (28.0 -> 29.3 MB over five
 * binds at ROI 10k; bench frame prints it per size). */
static void keep_freed_memory(void)
{
#ifdef __GLIBC__
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 64 << 20);
#endif
}

int main(int argc, char **argv)
{
    keep_freed_memory();
    if (argc >= 2) {
        const char *sub = argv[1];
        if (!strcmp(sub, "info"))
            return cmd_info(argc - 1, argv + 1);
        if (!strcmp(sub, "partition"))
            return cmd_partition(argc - 1, argv + 1);
        if (!strcmp(sub, "bench"))
            return bench_main(argc - 1, argv + 1);
        if (!strcmp(sub, "deform"))
            return cmd_deform(argc - 1, argv + 1);
        if (!strcmp(sub, "export"))
            return cmd_export(argc - 1, argv + 1);
        if (!strcmp(sub, "solvers"))
            return cmd_solvers(argc - 1, argv + 1);
    }
    return run_app(argc, argv);
}
