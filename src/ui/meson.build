# src/ui: the pure 2D interface (draw list, the font baked at build time, controls, widget drawing).
# DejaVu Sans comes from Debian's fonts-dejavu-core (licence: assets/README.md).
ui_font_ttf = '/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf'
if not import('fs').is_file(ui_font_ttf)
  error('the UI font ' + ui_font_ttf + ' is missing: install the Debian package fonts-dejavu-core (scripts/setup.sh does)')
endif
ui_font_c = custom_target('ui_font',
  input : ui_font_ttf,
  output : 'font_baked.c',
  command : [bake_font_exe, '@INPUT@', '@OUTPUT@', '32'])
mt_sources += files('draw.c', 'font.c', 'controls.c', 'timeline.c', 'widget_draw.c') + [ui_font_c]
