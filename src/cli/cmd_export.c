/* `morphtable export RECORDING --model MODEL --out FILE.glb`: replays a recording headless through the app and writes it as glTF morph targets + animation (DESIGN §6, §8). */
#include "cli/cli.h"

#include "anim/anim.h"
#include "anim/recording.h"
#include "app/app.h"
#include "core/atomic_file.h"
#include "core/clock.h"
#include "core/json.h"
#include "core/parse.h"
#include "input/replay.h"
#include "mesh/io.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char export_usage[] =
    "usage: morphtable export RECORDING --model MODEL --out FILE.glb [--tolerance T] [--up AXIS] [--json]\n"
    "  RECORDING      a replay script (docs/replay-format.md), replayed headless at 60 Hz\n"
    "  --model MODEL  the model the recording was made on (assets/spot.obj is the default model)\n"
    "  --out FILE     the .glb to write (all or nothing)\n"
    "  --tolerance T  largest vertex error of the key-pose blend, model units\n"
    "                 (default 1e-3 x the rest bounding-box diagonal; 0: keep every distinct frame)\n"
    "  --up AXIS      which axis of MODEL points up (x, y, z, -x, -y, -z; as the app's --up):\n"
    "                 the exported node turns it to glTF's +Y\n"
    "  --json         print the summary as JSON";

/* The recording's frames as the app shows them, and a progress line. */
typedef struct export_ctx {
    anim_store_t *store;
    uint32_t nv;
    uint64_t expected_frames; /* for the progress line */
    bool tty;
    int last_pct;
    mt_diag_t d;
} export_ctx_t;

static void show_progress(export_ctx_t *c, const char *stage, double frac)
{
    if (!c->tty)
        return;
    int pct = (int)floor(100.0 * fmin(1.0, fmax(0.0, frac)));
    if (pct == c->last_pct)
        return;
    c->last_pct = pct;
    fprintf(stderr, "\rmorphtable export: %s %3d%%", stage, pct);
    fflush(stderr);
}

static int on_frame(void *user, uint64_t frame, const float *positions, uint32_t nv, const float model[16])
{
    export_ctx_t *c = user;
    if (nv != c->nv) {
        cli_fail(MT_EXIT_INPUT, "export: frame %llu shows %u vertices, the model has %u",
                 (unsigned long long)frame, nv, c->nv);
        return 1;
    }
    if (anim_store_push(c->store, positions, model, &c->d)) {
        cli_fail(MT_EXIT_INPUT, "export: recording frame %llu: %s", (unsigned long long)frame, c->d.msg);
        return 1;
    }
    show_progress(c, "replaying", 0.5 * (double)(frame + 1) / (double)c->expected_frames);
    return 0;
}

static void on_export_progress(void *user, double frac)
{
    show_progress(user, "exporting", 0.5 + 0.5 * frac);
}

static void clear_progress(export_ctx_t *c)
{
    if (c->tty && c->last_pct >= 0) {
        fprintf(stderr, "\r%*s\r", 40, "");
        fflush(stderr);
    }
}

/* The recording by the recording rules (recording_parse: a touch or a layer
 * line before '# start', a bad '# L<n>' tag, a layer lifting a finger it did
 * not press are errors), then as the replay script the app plays. */
static int read_recording(const char *path, replay_script_t *script, mt_diag_t *d)
{
    char *text;
    size_t len;
    int err = replay_read_text(path, &text, &len, d);
    if (err)
        return err;
    recording_t rec;
    err = recording_parse(text, len, &rec, d);
    if (!err) {
        recording_free(&rec);
        err = replay_parse(text, len, script, d);
    }
    free(text);
    if (err)
        mt_diag_prefix(d, path);
    return err;
}

/* The output by the one rule (core/atomic_file.h), before the replay, so a
 * typo, a folder or a device does not cost (or survive) the whole replay;
 * `dir` gets the folder of the file it will replace, where the recording's
 * `capture` lines write. */
static int check_out(const char *path, char *dir, size_t len)
{
    char target[4096];
    mt_diag_t d = {{0}};
    if (mt_output_resolve(path, target, sizeof target, &d))
        return cli_fail(MT_EXIT_INPUT, "export: %s", d.msg);
    const char *slash = strrchr(target, '/');
    if (!slash)
        snprintf(dir, len, ".");
    else if (slash == target)
        snprintf(dir, len, "/");
    else
        snprintf(dir, len, "%.*s", (int)(slash - target), target);
    return 0;
}

/* A plain decimal (core/parse.h: no hex, inf or nan), finite, >= 0. */
static bool parse_tolerance(const char *s, double *out)
{
    double v;
    if (!mt_parse_decimal_str(s, &v) || !isfinite(v) || v < 0.0)
        return false;
    *out = v;
    return true;
}

static void print_json(const anim_export_stats_t *st, double seconds)
{
    json_writer_t w;
    json_init(&w, stdout);
    json_begin_object(&w);
    json_key(&w, "frames");
    json_int(&w, st->frames);
    json_key(&w, "keys");
    json_int(&w, st->keys);
    json_key(&w, "targets");
    json_int(&w, st->targets);
    json_key(&w, "moving_vertices");
    json_int(&w, st->moving_vertices);
    json_key(&w, "vertices");
    json_int(&w, st->vertices);
    json_key(&w, "bytes");
    json_int(&w, (int64_t)st->bytes);
    json_key(&w, "dense_bytes");
    json_int(&w, (int64_t)st->dense_bytes);
    json_key(&w, "max_error");
    json_double(&w, st->max_error);
    json_key(&w, "tolerance");
    json_double(&w, st->tolerance);
    json_key(&w, "seconds");
    json_double(&w, seconds);
    json_end_object(&w);
    fputc('\n', stdout);
}

int cmd_export(int argc, char **argv)
{
    const char *recording = NULL, *model = NULL, *out = NULL;
    double tolerance = ANIM_TOLERANCE_DEFAULT;
    bool json = false;
    mesh_up_t up = MESH_UP_POS_Y;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = NULL;
        int m = 0;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            puts(export_usage);
            return MT_EXIT_OK;
        } else if (!strcmp(a, "--json")) {
            json = true;
        } else if (!strcmp(a, "--up")) {
            /* Not cli_option: "-z" is a value here, not an option. */
            if (i + 1 >= argc || mesh_up_parse(argv[i + 1], &up) != 0)
                return cli_fail(MT_EXIT_USAGE, "export: --up '%s': expected x, y, z, -x, -y or -z",
                                i + 1 < argc ? argv[i + 1] : "");
            i++;
        } else if ((m = cli_option(argc, argv, &i, "--model", false, &v)) > 0) {
            model = v;
        } else if (m == 0 && (m = cli_option(argc, argv, &i, "--out", false, &v)) > 0) {
            out = v;
        } else if (m == 0 && (m = cli_option(argc, argv, &i, "--tolerance", true, &v)) > 0) {
            if (!parse_tolerance(v, &tolerance))
                return cli_fail(MT_EXIT_USAGE, "export: --tolerance '%s': expected a finite number >= 0 (model units)", v);
        } else if (m < 0) {
            return cli_fail(MT_EXIT_USAGE, "export: option '%s' needs a value (see export --help)", a);
        } else if (a[0] == '-' && a[1]) {
            return cli_fail(MT_EXIT_USAGE, "export: unknown option '%s' (see export --help)", a);
        } else if (recording) {
            return cli_fail(MT_EXIT_USAGE, "export: more than one RECORDING given ('%s' and '%s')", recording, a);
        } else {
            recording = a;
        }
    }
    if (!recording || !model || !out)
        return cli_fail(MT_EXIT_USAGE, "export: needs RECORDING, --model MODEL and --out FILE.glb (see export --help)");

    double t0 = mt_now();
    mt_diag_t d = {{0}};
    replay_script_t script = {0};
    mesh_t mesh = {0}, keep = {0};
    export_ctx_t c = {.last_pct = -1, .tty = isatty(STDERR_FILENO) == 1};
    char dir[4096];
    int status = MT_EXIT_INPUT;

    /* Every input and the output are checked before the replay starts. */
    if (check_out(out, dir, sizeof dir))
        goto out;
    if (read_recording(recording, &script, &d)) {
        cli_fail(MT_EXIT_INPUT, "%s", d.msg);
        goto out;
    }
    if (mesh_load(model, &mesh, &d)) {
        cli_fail(MT_EXIT_INPUT, "%s", d.msg);
        goto out;
    }
    /* The app takes the mesh over; the export needs the rest pose and faces after it. */
    if (mesh_copy(&keep, &mesh)) {
        cli_fail(MT_EXIT_INPUT, "export: out of memory copying %s", model);
        goto out;
    }
    if (anim_store_create(keep.positions, keep.vertex_count, &c.store, &d)) {
        cli_fail(MT_EXIT_INPUT, "export: %s: %s", model, d.msg);
        goto out;
    }
    c.nv = keep.vertex_count;
    double t_last = script.count ? script.cmds[script.count - 1].time_ms / 1000.0 : 0.0;
    c.expected_frames = (uint64_t)ceil(t_last * 60.0) + 1;

    app_options_t o = {
        .headless = true,
        .capture_dir = dir, /* `capture` lines of the recording write next to the .glb */
        .replay_path = recording, /* for messages: the script itself is `script` */
        .script = &script,
        .model_mesh = &mesh,
        .on_frame = on_frame,
        .hook_user = &c,
        .quiet = true,
        .up = up,
    };
    status = app_run(&o);
    if (status != MT_EXIT_OK) {
        clear_progress(&c);
        goto out; /* the app or the hook said why */
    }
    status = MT_EXIT_INPUT;
    if (anim_store_frame_count(c.store) == 0) {
        clear_progress(&c);
        cli_fail(MT_EXIT_INPUT, "%s: the replay produced no frames", recording);
        goto out;
    }

    anim_export_desc_t desc = {
        .rest = keep.positions,
        .vertex_count = keep.vertex_count,
        .faces = keep.faces,
        .face_count = keep.face_count,
        .look = &keep.look,
        .frames = c.store,
        .tolerance = tolerance,
        .progress = on_export_progress,
        .progress_user = &c,
    };
    anim_export_stats_t st;
    int err = anim_export_glb(out, &desc, &st, &d);
    clear_progress(&c);
    if (err) {
        cli_fail(MT_EXIT_INPUT, "export: %s", d.msg);
        goto out;
    }
    double seconds = mt_now() - t0;
    char safe_rec[4 * 4096 + 1], safe_out[4 * 4096 + 1];
    if (json)
        print_json(&st, seconds);
    else
        printf("exported %s: %u frames -> %u key poses (%u morph targets, %u of %u vertices move, %u transform keys), "
               "%llu bytes (dense %llu), max error %.3g (tolerance %.3g), %.0f ms -> %s\n",
               cli_safe(recording, safe_rec, sizeof safe_rec), st.frames, st.keys, st.targets, st.moving_vertices, st.vertices, st.transform_keys,
               (unsigned long long)st.bytes, (unsigned long long)st.dense_bytes, st.max_error, st.tolerance,
               1e3 * seconds, cli_safe(out, safe_out, sizeof safe_out));
    status = fflush(stdout) == 0 ? MT_EXIT_OK : MT_EXIT_INPUT;
out:
    anim_store_destroy(&c.store);
    mesh_free(&keep);
    mesh_free(&mesh);
    replay_script_free(&script);
    return status;
}
