# src/render: Vulkan context, offscreen target, swapchain, pipelines, capture.
mt_render_sources += files()
