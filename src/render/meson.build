# src/render: Vulkan context, offscreen target, swapchain, pipelines, overlay, capture.
# swapchain.c compiles to stubs (MT_ERR_UNSUPPORTED) without MT_HAVE_GLFW.
mt_render_sources += files(
  'buffers.c',
  'capture.c',
  'model.c',
  'offscreen.c',
  'overlay.c',
  'overlay_layer.c',
  'pipeline.c',
  'render.c',
  'render_pin.c',
  'swapchain.c',
  'view.c',
  'vk_context.c',
  'vk_util.c',
)
