/* Render pass, descriptor layouts and pool, shader modules, the shaded-mesh pipeline variants and texture samplers. */
#include "render/render_internal.h"

#include <stdio.h>
#include <string.h>

static int render_pass_create(render_t *r, mt_diag_t *d)
{
    VkImageLayout final_layout =
        r->headless ? VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL : VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    bool msaa = r->samples > 1;

    /* The single-sample image the frame ends up in: the resolve target with
     * MSAA, the colour attachment itself without. Its old contents never
     * matter (the clear or the resolve overwrites every pixel). */
    VkAttachmentDescription out = {
        .format = r->color_format,
        .samples = VK_SAMPLE_COUNT_1_BIT,
        .loadOp = msaa ? VK_ATTACHMENT_LOAD_OP_DONT_CARE : VK_ATTACHMENT_LOAD_OP_CLEAR,
        .storeOp = VK_ATTACHMENT_STORE_OP_STORE,
        .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE,
        .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .finalLayout = final_layout,
    };
    VkAttachmentDescription ms = {
        .format = r->color_format,
        .samples = r->samples,
        .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR,
        .storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE,
        .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .finalLayout = VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL,
    };
    VkAttachmentDescription depth = {
        .format = r->depth_format,
        .samples = r->samples,
        .loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR,
        .storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE,
        .stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE,
        .initialLayout = VK_IMAGE_LAYOUT_UNDEFINED,
        .finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    /* Attachment order (offscreen.c and swapchain.c build framebuffers in it):
     * MSAA: 0 multisampled colour, 1 depth, 2 resolve; else: 0 colour, 1 depth. */
    VkAttachmentDescription atts[3];
    uint32_t natt = 0;
    if (msaa) {
        atts[natt++] = ms;
        atts[natt++] = depth;
        atts[natt++] = out;
    } else {
        atts[natt++] = out;
        atts[natt++] = depth;
    }
    VkAttachmentReference color_ref = {0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkAttachmentReference depth_ref = {1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkAttachmentReference resolve_ref = {2, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription sub = {
        .pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS,
        .colorAttachmentCount = 1,
        .pColorAttachments = &color_ref,
        .pResolveAttachments = msaa ? &resolve_ref : NULL,
        .pDepthStencilAttachment = &depth_ref,
    };

    const VkPipelineStageFlags att_stages = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                                            VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT |
                                            VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    VkSubpassDependency deps[2] = {
        /* The attachments (MSAA colour, depth, the headless target) are shared
         * by all frames in flight: frame N+1 may write them only after frame
         * N's writes (WAW), and headless only after the capture copy read
         * the previous frame (WAR, an execution dependency on TRANSFER).
         * Windowed, this also orders the layout transition after the acquire
         * semaphore wait, which happens at COLOR_ATTACHMENT_OUTPUT. */
        {
            .srcSubpass = VK_SUBPASS_EXTERNAL,
            .dstSubpass = 0,
            .srcStageMask = att_stages | (r->headless ? VK_PIPELINE_STAGE_TRANSFER_BIT : 0),
            .dstStageMask = att_stages,
            .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT |
                             VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
            .dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT |
                             VK_ACCESS_COLOR_ATTACHMENT_READ_BIT |
                             VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT |
                             VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT,
        },
        /* Headless: the capture copy reads what the resolve (or the colour
         * store) wrote. Windowed: presentation waits on a semaphore, which
         * the implicit dependency to BOTTOM_OF_PIPE covers. */
        {
            .srcSubpass = 0,
            .dstSubpass = VK_SUBPASS_EXTERNAL,
            .srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
            .dstStageMask = r->headless ? VK_PIPELINE_STAGE_TRANSFER_BIT
                                        : VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT,
            .srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT,
            .dstAccessMask = r->headless ? VK_ACCESS_TRANSFER_READ_BIT : 0,
        },
    };
    VkRenderPassCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO,
        .attachmentCount = natt,
        .pAttachments = atts,
        .subpassCount = 1,
        .pSubpasses = &sub,
        .dependencyCount = 2,
        .pDependencies = deps,
    };
    VkResult res = vkCreateRenderPass(r->device, &ci, NULL, &r->render_pass);
    if (res != VK_SUCCESS) {
        r->render_pass = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateRenderPass", res, "%u samples", (unsigned)r->samples);
    }
    return 0;
}

int render__shader_module(render_t *r, const unsigned char *code, unsigned long size,
                          const char *name, VkShaderModule *out, mt_diag_t *d)
{
    if (size == 0 || size % 4 != 0)
        return mt_diag_set(d, MT_ERR_FORMAT,
                           "embedded SPIR-V %s has %lu bytes (not a multiple of 4)", name, size);
    VkShaderModuleCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO,
        .codeSize = size,
        /* scripts/embed.c aligns the array to 16 bytes. */
        .pCode = (const uint32_t *)(const void *)code,
    };
    VkResult res = vkCreateShaderModule(r->device, &ci, NULL, out);
    if (res != VK_SUCCESS) {
        *out = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateShaderModule", res, "%s", name);
    }
    return 0;
}

static int layouts_create(render_t *r, mt_diag_t *d)
{
    VkDescriptorSetLayoutBinding b = {
        .binding = 0,
        .descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
        .descriptorCount = 1,
        .stageFlags = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT,
    };
    VkDescriptorSetLayoutCreateInfo lci = {
        .sType = VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO,
        .bindingCount = 1,
        .pBindings = &b,
    };
    VkResult res = vkCreateDescriptorSetLayout(r->device, &lci, NULL, &r->set_layout);
    if (res != VK_SUCCESS) {
        r->set_layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorSetLayout", res, "frame uniforms");
    }
    /* Set 1: the material's base colour texture. */
    VkDescriptorSetLayoutBinding tb = {
        .binding = 0,
        .descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
        .descriptorCount = 1,
        .stageFlags = VK_SHADER_STAGE_FRAGMENT_BIT,
    };
    lci.pBindings = &tb;
    res = vkCreateDescriptorSetLayout(r->device, &lci, NULL, &r->material_layout);
    if (res != VK_SUCCESS) {
        r->material_layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorSetLayout", res, "material texture");
    }
    VkDescriptorPoolSize ps = {VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, RENDER_FRAMES_IN_FLIGHT};
    VkDescriptorPoolCreateInfo pci = {
        .sType = VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO,
        .maxSets = RENDER_FRAMES_IN_FLIGHT,
        .poolSizeCount = 1,
        .pPoolSizes = &ps,
    };
    res = vkCreateDescriptorPool(r->device, &pci, NULL, &r->desc_pool);
    if (res != VK_SUCCESS) {
        r->desc_pool = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateDescriptorPool", res, "frame uniforms");
    }
    VkDescriptorSetLayout sets[2] = {r->set_layout, r->material_layout};
    VkPushConstantRange pcr = {VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT, 0,
                               sizeof(render_material_push_t)};
    VkPipelineLayoutCreateInfo plci = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO,
        .setLayoutCount = 2,
        .pSetLayouts = sets,
        .pushConstantRangeCount = 1,
        .pPushConstantRanges = &pcr,
    };
    res = vkCreatePipelineLayout(r->device, &plci, NULL, &r->pipeline_layout);
    if (res != VK_SUCCESS) {
        r->pipeline_layout = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreatePipelineLayout", res, "mesh");
    }
    return 0;
}

int render__graphics_pipeline(render_t *r, const render_pipeline_desc_t *pd, VkPipeline *out, mt_diag_t *d)
{
    VkShaderModule vs = VK_NULL_HANDLE, fs = VK_NULL_HANDLE;
    *out = VK_NULL_HANDLE;
    int err = render__shader_module(r, pd->vert, pd->vert_size, pd->vert_name, &vs, d);
    if (!err)
        err = render__shader_module(r, pd->frag, pd->frag_size, pd->frag_name, &fs, d);
    if (err)
        goto out;
    VkPipelineShaderStageCreateInfo stages[2] = {
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
         .stage = VK_SHADER_STAGE_VERTEX_BIT,
         .module = vs,
         .pName = "main",
         .pSpecializationInfo = pd->spec},
        {.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO,
         .stage = VK_SHADER_STAGE_FRAGMENT_BIT,
         .module = fs,
         .pName = "main",
         .pSpecializationInfo = pd->spec},
    };
    VkPipelineInputAssemblyStateCreateInfo ia = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO,
        .topology = VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST,
    };
    VkPipelineViewportStateCreateInfo vp = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO,
        .viewportCount = 1,
        .scissorCount = 1,
    };
    /* No culling unless asked (closed outward meshes, single-sided
     * materials): deformed or open meshes show their inside, which the
     * fragment shader lights two-sided, and overlay callers need not care
     * about winding in y-down pixels. m4_perspective flips y, so faces
     * counter-clockwise in the world stay counter-clockwise on screen. */
    VkPipelineRasterizationStateCreateInfo rs = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO,
        .polygonMode = VK_POLYGON_MODE_FILL,
        .cullMode = pd->cull ? VK_CULL_MODE_BACK_BIT : VK_CULL_MODE_NONE,
        .frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE,
        .lineWidth = 1.0f,
    };
    /* One sample count for the subpass's one colour attachment. */
    VkPipelineMultisampleStateCreateInfo ms = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO,
        .rasterizationSamples = pd->samples ? pd->samples : r->samples,
    };
    VkPipelineDepthStencilStateCreateInfo ds = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO,
        .depthTestEnable = pd->depth ? VK_TRUE : VK_FALSE,
        .depthWriteEnable = pd->depth && !pd->blend ? VK_TRUE : VK_FALSE,
        .depthCompareOp = pd->depth ? VK_COMPARE_OP_LESS : VK_COMPARE_OP_ALWAYS,
    };
    /* Straight alpha, "over". The attachment is sRGB, so the blend reads,
     * blends and writes in linear light. */
    VkPipelineColorBlendAttachmentState cba = {
        .blendEnable = pd->blend ? VK_TRUE : VK_FALSE,
        .srcColorBlendFactor = pd->premultiplied ? VK_BLEND_FACTOR_ONE : VK_BLEND_FACTOR_SRC_ALPHA,
        .dstColorBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA,
        .colorBlendOp = VK_BLEND_OP_ADD,
        .srcAlphaBlendFactor = VK_BLEND_FACTOR_ONE,
        .dstAlphaBlendFactor = VK_BLEND_FACTOR_ONE_MINUS_SRC_ALPHA,
        .alphaBlendOp = VK_BLEND_OP_ADD,
        .colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT |
                          VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT,
    };
    VkPipelineColorBlendStateCreateInfo cb = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO,
        .attachmentCount = 1,
        .pAttachments = &cba,
    };
    /* Viewport and scissor are dynamic so a resize needs no new pipeline, and
     * what record() sets once stays valid across pipeline switches. */
    VkDynamicState dyn[2] = {VK_DYNAMIC_STATE_VIEWPORT, VK_DYNAMIC_STATE_SCISSOR};
    VkPipelineDynamicStateCreateInfo dy = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_DYNAMIC_STATE_CREATE_INFO,
        .dynamicStateCount = 2,
        .pDynamicStates = dyn,
    };
    VkGraphicsPipelineCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO,
        .stageCount = 2,
        .pStages = stages,
        .pVertexInputState = pd->vertex_input,
        .pInputAssemblyState = &ia,
        .pViewportState = &vp,
        .pRasterizationState = &rs,
        .pMultisampleState = &ms,
        .pDepthStencilState = &ds,
        .pColorBlendState = &cb,
        .pDynamicState = &dy,
        .layout = pd->layout,
        .renderPass = pd->pass ? pd->pass : r->render_pass,
        .subpass = 0,
    };
    VkResult res = vkCreateGraphicsPipelines(r->device, VK_NULL_HANDLE, 1, &ci, NULL, out);
    if (res != VK_SUCCESS) {
        *out = VK_NULL_HANDLE;
        err = render__vk_fail(d, "vkCreateGraphicsPipelines", res, pd->label);
    }
out:
    if (vs)
        vkDestroyShaderModule(r->device, vs, NULL);
    if (fs)
        vkDestroyShaderModule(r->device, fs, NULL);
    return err;
}

int render__mesh_pipeline(render_t *r, uint32_t key, VkPipeline *out, mt_diag_t *d)
{
    if (key >= RENDER_KEY_COUNT)
        return mt_diag_set(d, MT_ERR_INVALID, "mesh pipeline variant %u does not exist", key);
    if (r->pipelines[key]) {
        *out = r->pipelines[key];
        return 0;
    }
    /* Five streams: 0 position, 1 normal (every frame), 2 tint (on events),
     * 3 texture coordinates, 4 vertex colour (static). A stream the variant
     * does not read has stride 0 (one element of a dummy buffer). */
    static const struct {
        VkFormat format;
        uint32_t stride;
        uint32_t needs; /* RENDER_KEY_* that makes the stream read; 0: always */
    } streams[5] = {
        {VK_FORMAT_R32G32B32_SFLOAT, 12, 0},
        {VK_FORMAT_R32G32B32_SFLOAT, 12, 0},
        {VK_FORMAT_R32G32B32A32_SFLOAT, 16, RENDER_KEY_TINT},
        {VK_FORMAT_R32G32_SFLOAT, 8, RENDER_KEY_TEXTURED},
        {VK_FORMAT_R32G32B32A32_SFLOAT, 16, RENDER_KEY_VCOLOR},
    };
    VkVertexInputBindingDescription bind[5];
    VkVertexInputAttributeDescription attr[5];
    for (uint32_t i = 0; i < 5; i++) {
        uint32_t stride = !streams[i].needs || (key & streams[i].needs) ? streams[i].stride : 0;
        bind[i] = (VkVertexInputBindingDescription){i, stride, VK_VERTEX_INPUT_RATE_VERTEX};
        attr[i] = (VkVertexInputAttributeDescription){i, i, streams[i].format, 0};
    }
    VkPipelineVertexInputStateCreateInfo vi = {
        .sType = VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO,
        .vertexBindingDescriptionCount = 5,
        .pVertexBindingDescriptions = bind,
        .vertexAttributeDescriptionCount = 5,
        .pVertexAttributeDescriptions = attr,
    };
    /* shaders/mesh.*: constant_id 0..5 = TEXTURED, VCOLOR, TINT, UNLIT, MASK, BLEND (booleans are 32-bit). */
    VkBool32 values[6];
    VkSpecializationMapEntry entries[6];
    for (uint32_t i = 0; i < 6; i++) {
        values[i] = (key >> i) & 1u;
        entries[i] = (VkSpecializationMapEntry){i, i * (uint32_t)sizeof(VkBool32), sizeof(VkBool32)};
    }
    VkSpecializationInfo spec = {6, entries, sizeof values, values};
    char label[48];
    snprintf(label, sizeof label, "mesh (variant %u)", key);
    render_pipeline_desc_t pd = {
        .label = label,
        .vert = mt_shader_mesh_vert, .vert_size = mt_shader_mesh_vert_size, .vert_name = "mesh.vert",
        .frag = mt_shader_mesh_frag, .frag_size = mt_shader_mesh_frag_size, .frag_name = "mesh.frag",
        .vertex_input = &vi,
        .depth = true,
        .blend = (key & RENDER_KEY_BLEND) != 0,
        .cull = (key & RENDER_KEY_CULL) != 0,
        .spec = &spec,
        .layout = r->pipeline_layout,
    };
    int err = render__graphics_pipeline(r, &pd, &r->pipelines[key], d);
    *out = r->pipelines[key];
    return err;
}

int render__sampler(render_t *r, uint8_t wrap_s, uint8_t wrap_t, bool nearest, bool mipmaps, VkSampler *out,
                    mt_diag_t *d)
{
    static const VkSamplerAddressMode modes[3] = {VK_SAMPLER_ADDRESS_MODE_REPEAT,
                                                  VK_SAMPLER_ADDRESS_MODE_CLAMP_TO_EDGE,
                                                  VK_SAMPLER_ADDRESS_MODE_MIRRORED_REPEAT};
    wrap_s = wrap_s < 3 ? wrap_s : 0;
    wrap_t = wrap_t < 3 ? wrap_t : 0;
    uint32_t i = ((wrap_s * 3u + wrap_t) * 2u + (nearest ? 1u : 0u)) * 2u + (mipmaps ? 1u : 0u);
    if (r->samplers[i]) {
        *out = r->samplers[i];
        return 0;
    }
    /* Minification is always linear (trilinear with mipmaps): glTF's
     * NEAREST_MIPMAP_* would alias under a turning model. */
    VkSamplerCreateInfo ci = {
        .sType = VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO,
        .magFilter = nearest ? VK_FILTER_NEAREST : VK_FILTER_LINEAR,
        .minFilter = VK_FILTER_LINEAR,
        .mipmapMode = VK_SAMPLER_MIPMAP_MODE_LINEAR,
        .addressModeU = modes[wrap_s],
        .addressModeV = modes[wrap_t],
        .addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT,
        .maxLod = mipmaps ? VK_LOD_CLAMP_NONE : 0.0f,
    };
    VkResult res = vkCreateSampler(r->device, &ci, NULL, &r->samplers[i]);
    if (res != VK_SUCCESS) {
        r->samplers[i] = VK_NULL_HANDLE;
        return render__vk_fail(d, "vkCreateSampler", res, "texture sampler");
    }
    *out = r->samplers[i];
    return 0;
}

int render__pipeline_create(render_t *r, mt_diag_t *d)
{
    int err = render_pass_create(r, d);
    if (!err)
        err = layouts_create(r, d);
    /* The plain variant (a model without appearance) up front; the others with their mesh. */
    VkPipeline p;
    if (!err)
        err = render__mesh_pipeline(r, 0, &p, d);
    return err;
}

void render__pipeline_destroy(render_t *r)
{
    if (!r->device)
        return;
    for (uint32_t i = 0; i < RENDER_KEY_COUNT; i++)
        if (r->pipelines[i])
            vkDestroyPipeline(r->device, r->pipelines[i], NULL);
    for (size_t i = 0; i < sizeof r->samplers / sizeof r->samplers[0]; i++)
        if (r->samplers[i])
            vkDestroySampler(r->device, r->samplers[i], NULL);
    if (r->pipeline_layout)
        vkDestroyPipelineLayout(r->device, r->pipeline_layout, NULL);
    if (r->desc_pool)
        vkDestroyDescriptorPool(r->device, r->desc_pool, NULL);
    if (r->set_layout)
        vkDestroyDescriptorSetLayout(r->device, r->set_layout, NULL);
    if (r->material_layout)
        vkDestroyDescriptorSetLayout(r->device, r->material_layout, NULL);
    if (r->render_pass)
        vkDestroyRenderPass(r->device, r->render_pass, NULL);
    memset(r->pipelines, 0, sizeof r->pipelines);
    memset(r->samplers, 0, sizeof r->samplers);
    r->pipeline_layout = VK_NULL_HANDLE;
    r->desc_pool = VK_NULL_HANDLE;
    r->set_layout = VK_NULL_HANDLE;
    r->material_layout = VK_NULL_HANDLE;
    r->render_pass = VK_NULL_HANDLE;
}
