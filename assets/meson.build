# The embedded default model (Spot, public domain: see assets/README.md).
mt_asset_generated += custom_target('default_model',
  input : 'spot.obj',
  output : 'default_model.c',
  command : [embed_exe, '@INPUT@', '@OUTPUT@', 'mt_default_model_obj'])
