/* Build-time tool: rasterises a TrueType font into a one-channel coverage atlas plus glyph metrics,
 * as C source (src/ui). */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* stb_truetype is a single-header library (Debian libstb-dev); its
 * implementation is compiled into this tool only. It does not build cleanly
 * under the project's warning flags, which are not ours to fix. */
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-prototypes"
#pragma GCC diagnostic ignored "-Wimplicit-fallthrough"
#endif
#define STB_TRUETYPE_IMPLEMENTATION
#define STBTT_STATIC
#include <stb/stb_truetype.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

/* usage: bake_font FONT.ttf OUTPUT.c PX
 *
 * Bakes the printable ASCII characters 32..126, then U+2026 (the ellipsis
 * that status lines use), at PX pixels per em into an atlas ATLAS_W wide whose
 * height is the next power of two that holds every glyph. Each glyph's bitmap
 * is surrounded by PAD empty texels so linear filtering never bleeds a
 * neighbour in; the glyph's quad includes one texel of that border so the
 * filtered edge is not cut off. The output is a pure function of the font file
 * and PX (fixed order, no timestamps), so the build is reproducible.
 *
 * Writes, for src/ui/font_data.h: ui__font_atlas[] (rows top to bottom),
 * ui__font_atlas_w/h, ui__font_glyphs[] and the font-wide metrics. */
#define ATLAS_W 512
#define PAD 2
#define QUAD_BORDER 1

static const int extra_codepoints[] = {0x2026};
#define N_ASCII (126 - 32 + 1)
#define N_EXTRA ((int)(sizeof extra_codepoints / sizeof extra_codepoints[0]))
#define N_GLYPHS (N_ASCII + N_EXTRA)

typedef struct glyph {
    int codepoint;
    int bx0, by0, bx1, by1; /* bitmap box relative to pen and baseline, y down */
    int ax, ay;             /* atlas position of the bitmap's top-left */
    float advance;
} glyph_t;

static unsigned char *read_all(const char *path, long *len)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        perror(path);
        return NULL;
    }
    unsigned char *buf = NULL;
    if (fseek(f, 0, SEEK_END) == 0) {
        long n = ftell(f);
        if (n > 0 && fseek(f, 0, SEEK_SET) == 0) {
            buf = malloc((size_t)n);
            if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
                free(buf);
                buf = NULL;
            }
            *len = n;
        }
    }
    fclose(f);
    if (!buf)
        fprintf(stderr, "bake_font: cannot read %s\n", path);
    return buf;
}

static int codepoint_of(int i)
{
    return i < N_ASCII ? 32 + i : extra_codepoints[i - N_ASCII];
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: bake_font FONT.ttf OUTPUT.c PX\n");
        return 2;
    }
    int px = atoi(argv[3]);
    if (px < 8 || px > 128) {
        fprintf(stderr, "bake_font: PX is %s: expected 8..128\n", argv[3]);
        return 2;
    }
    long len = 0;
    unsigned char *ttf = read_all(argv[1], &len);
    if (!ttf)
        return 1;
    /* stb_truetype trusts its input: check the sfnt magic (TrueType 1.0,
     * 'true', 'OTTO') before handing it over. */
    stbtt_fontinfo font;
    bool magic = len >= 12 && (memcmp(ttf, "\0\1\0\0", 4) == 0 || memcmp(ttf, "true", 4) == 0 ||
                               memcmp(ttf, "OTTO", 4) == 0);
    int offset = magic ? stbtt_GetFontOffsetForIndex(ttf, 0) : -1;
    if (offset < 0 || !stbtt_InitFont(&font, ttf, offset)) {
        fprintf(stderr, "bake_font: %s is not a TrueType font stb_truetype can read\n", argv[1]);
        free(ttf);
        return 1;
    }
    /* px is the em size, as CSS font-size: the UI asks for sizes in em pixels. */
    float scale = stbtt_ScaleForMappingEmToPixels(&font, (float)px);
    int ascent, descent, line_gap;
    stbtt_GetFontVMetrics(&font, &ascent, &descent, &line_gap);

    /* Shelf packing in codepoint order: deterministic and good enough for 96
     * glyphs (the atlas is ~50% full). */
    glyph_t g[N_GLYPHS];
    int x = PAD, y = PAD, shelf_h = 0;
    for (int i = 0; i < N_GLYPHS; i++) {
        glyph_t *q = &g[i];
        q->codepoint = codepoint_of(i);
        if (stbtt_FindGlyphIndex(&font, q->codepoint) == 0) {
            fprintf(stderr, "bake_font: %s has no glyph for U+%04X\n", argv[1],
                    (unsigned)q->codepoint);
            free(ttf);
            return 1;
        }
        int adv, lsb;
        stbtt_GetCodepointHMetrics(&font, q->codepoint, &adv, &lsb);
        q->advance = (float)adv * scale;
        stbtt_GetCodepointBitmapBox(&font, q->codepoint, scale, scale, &q->bx0, &q->by0, &q->bx1,
                                    &q->by1);
        int w = q->bx1 - q->bx0, h = q->by1 - q->by0;
        if (w <= 0 || h <= 0) { /* the space: no bitmap */
            q->bx0 = q->by0 = q->bx1 = q->by1 = 0;
            q->ax = q->ay = 0;
            continue;
        }
        if (x + w + PAD > ATLAS_W) {
            x = PAD;
            y += shelf_h + PAD;
            shelf_h = 0;
        }
        q->ax = x;
        q->ay = y;
        x += w + PAD;
        if (h > shelf_h)
            shelf_h = h;
    }
    int used_h = y + shelf_h + PAD, atlas_h = 16;
    while (atlas_h < used_h)
        atlas_h *= 2;

    unsigned char *atlas = calloc((size_t)ATLAS_W * (size_t)atlas_h, 1);
    if (!atlas) {
        fprintf(stderr, "bake_font: out of memory\n");
        free(ttf);
        return 1;
    }
    for (int i = 0; i < N_GLYPHS; i++) {
        glyph_t *q = &g[i];
        int w = q->bx1 - q->bx0, h = q->by1 - q->by0;
        if (w > 0 && h > 0)
            stbtt_MakeCodepointBitmap(&font, atlas + (size_t)q->ay * ATLAS_W + (size_t)q->ax, w, h,
                                      ATLAS_W, scale, scale, q->codepoint);
    }
    int cap_x0, cap_y0, cap_x1, cap_y1;
    stbtt_GetCodepointBitmapBox(&font, 'H', scale, scale, &cap_x0, &cap_y0, &cap_x1, &cap_y1);

    FILE *out = fopen(argv[2], "w");
    if (!out) {
        perror(argv[2]);
        free(atlas);
        free(ttf);
        return 1;
    }
    const char *base = strrchr(argv[1], '/');
    base = base ? base + 1 : argv[1];
    fprintf(out, "/* Generated by scripts/bake_font.c from %s at %d px per em; do not edit. */\n",
            base, px);
    fprintf(out, "#include \"ui/font_data.h\"\n\n");
    fprintf(out, "const float ui__font_bake_px = %d.0f;\n", px);
    fprintf(out, "const float ui__font_ascent = %.4ff;\n", (double)((float)ascent * scale));
    fprintf(out, "const float ui__font_descent = %.4ff;\n", (double)((float)descent * scale));
    fprintf(out, "const float ui__font_line_gap = %.4ff;\n", (double)((float)line_gap * scale));
    fprintf(out, "const float ui__font_cap_height = %d.0f;\n", -cap_y0);
    fprintf(out, "const uint32_t ui__font_atlas_w = %d, ui__font_atlas_h = %d;\n", ATLAS_W,
            atlas_h);
    fprintf(out, "const uint32_t ui__font_glyph_count = %d;\n\n", N_GLYPHS);
    fprintf(out, "/* codepoint, advance, quad x0 y0 x1 y1 (pixels from pen/baseline, y down), "
                 "atlas texels x0 y0 x1 y1 */\n");
    fprintf(out, "const ui__glyph_t ui__font_glyphs[%d] = {\n", N_GLYPHS);
    for (int i = 0; i < N_GLYPHS; i++) {
        const glyph_t *q = &g[i];
        int w = q->bx1 - q->bx0, h = q->by1 - q->by0;
        int b = (w > 0 && h > 0) ? QUAD_BORDER : 0;
        fprintf(out, "    {%d, %.4ff, %d, %d, %d, %d, %d, %d, %d, %d},\n", q->codepoint,
                (double)q->advance, q->bx0 - b, q->by0 - b, q->bx1 + b, q->by1 + b, q->ax - b,
                q->ay - b, q->ax + w + b, q->ay + h + b);
    }
    fprintf(out, "};\n\n");
    fprintf(out, "const uint8_t ui__font_atlas[%d] = {\n", ATLAS_W * atlas_h);
    for (long i = 0; i < (long)ATLAS_W * atlas_h; i++)
        fprintf(out, "%u,%s", (unsigned)atlas[i], (i % 32 == 31) ? "\n" : "");
    fprintf(out, "};\n");
    int bad = ferror(out);
    if (fclose(out) != 0 || bad) {
        fprintf(stderr, "bake_font: failed writing %s\n", argv[2]);
        remove(argv[2]);
        bad = 1;
    }
    free(atlas);
    free(ttf);
    return bad ? 1 : 0;
}
