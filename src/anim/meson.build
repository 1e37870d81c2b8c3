# src/anim: recordings, keyframe reduction, glTF export (pure: no ECS, no Vulkan).
mt_sources += files('frames.c', 'glb.c', 'glb_look.c', 'recording.c', 'reduce.c', 'trs.c')
