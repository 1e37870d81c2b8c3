/* Private: the font atlas and glyph metrics that scripts/bake_font.c generates at build time. */
#ifndef MT_UI_FONT_DATA_H
#define MT_UI_FONT_DATA_H

#include <stdint.h>

/* One glyph at the bake size. The quad (q*) is in pixels relative to the pen
 * position on the baseline, y down, and already includes one empty texel of
 * border so linear filtering is not cut off; t* are the matching atlas texel
 * edges. A glyph without a bitmap (the space) has an empty quad. */
typedef struct ui__glyph {
    int32_t codepoint;
    float advance;
    int16_t qx0, qy0, qx1, qy1;
    int16_t tx0, ty0, tx1, ty1;
} ui__glyph_t;

extern const float ui__font_bake_px; /* pixels per em of the bake */
extern const float ui__font_ascent;  /* above the baseline, > 0 */
extern const float ui__font_descent; /* below the baseline, < 0 */
extern const float ui__font_line_gap;
extern const float ui__font_cap_height; /* height of 'H' */
extern const uint32_t ui__font_atlas_w, ui__font_atlas_h;
extern const uint32_t ui__font_glyph_count;
/* ASCII 32..126 at index codepoint - 32, then the extra code points in
 * increasing order (U+2026). */
extern const ui__glyph_t ui__font_glyphs[];
extern const uint8_t ui__font_atlas[]; /* ui__font_atlas_w * ui__font_atlas_h, rows top to bottom */

#endif
