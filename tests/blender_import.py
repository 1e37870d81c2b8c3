# Imports a morphtable .glb in headless Blender and checks the shape keys and the action (tests/test_export.c),
# and with "textured" the appearance: a UV map, a colour attribute, materials with an image texture (tests/test_glb.c).
#   blender -b --factory-startup --python-exit-code 3 --python tests/blender_import.py -- FILE.glb SHAPE_KEYS VERTICES [textured]
# Prints one line "blender_import: ok ..." or "blender_import: FAILED ..." and exits 0 or 1.
import sys

# Debian 12's Blender 3.4 glTF importer still uses numpy.bool, which numpy >= 1.24 removed (DESIGN §6).
import numpy
numpy.bool = bool

import bpy  # noqa: E402


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if len(argv) not in (3, 4) or (len(argv) == 4 and argv[3] != "textured"):
        print("blender_import: FAILED usage: -- FILE.glb SHAPE_KEYS VERTICES [textured]")
        return 1
    path, want_keys, want_verts = argv[0], int(argv[1]), int(argv[2])
    textured = len(argv) == 4
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.import_scene.gltf(filepath=path)
    if result != {"FINISHED"}:
        print("blender_import: FAILED import returned %s" % result)
        return 1
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    if len(meshes) != 1:
        print("blender_import: FAILED %d mesh objects" % len(meshes))
        return 1
    me = meshes[0].data
    keys = me.shape_keys.key_blocks if me.shape_keys else []
    actions = list(bpy.data.actions)
    names = [k.name for k in keys]
    msg = "%d shape keys (want %d), %d vertices (want %d), %d actions, frame range %s, keys %s" % (
        len(keys), want_keys, len(me.vertices), want_verts, len(actions),
        [tuple(a.frame_range) for a in actions], names[:4] + (["..."] if len(names) > 4 else []))
    ok = len(keys) == want_keys and len(me.vertices) == want_verts and len(actions) >= 1
    # Each target is named after its first key frame (60 Hz); there its shape-key value must be 1.
    sk_action = me.shape_keys.animation_data.action if me.shape_keys and me.shape_keys.animation_data else None
    fps = bpy.context.scene.render.fps / bpy.context.scene.render.fps_base
    checked, worst = 0, 0.0
    for k in keys[1:]:
        if not k.name.startswith("frame_") or sk_action is None:
            continue
        fc = sk_action.fcurves.find('key_blocks["%s"].value' % k.name)
        if fc is None:
            ok = False
            msg += "; no animation curve for %s" % k.name
            continue
        worst = max(worst, abs(fc.evaluate(int(k.name[6:]) / 60.0 * fps) - 1.0))
        checked += 1
    msg += "; %d shape-key curves checked at their key frames, worst |value - 1| %.2g" % (checked, worst)
    ok = ok and checked == len(keys) - 1 and worst < 1e-3
    if textured:
        # What a user sees in Blender: the texture on the model, and its colours.
        colors = getattr(me, "color_attributes", None)
        ncol = len(colors) if colors is not None else len(me.vertex_colors)
        images = [n.image for m in me.materials if m and m.use_nodes and m.node_tree
                  for n in m.node_tree.nodes if n.type == "TEX_IMAGE" and n.image]
        sizes = [tuple(i.size) for i in images]
        msg += "; %d UV maps, %d colour attributes, %d materials, images %s" % (
            len(me.uv_layers), ncol, len(me.materials), sizes)
        ok = ok and len(me.uv_layers) >= 1 and ncol >= 1 and len(images) >= 1 and all(w > 0 and h > 0 for w, h in sizes)
    print("blender_import: %s %s" % ("ok" if ok else "FAILED", msg))
    return 0 if ok else 1


sys.exit(main())
