/* Every public header must compile as strict C99 (-std=c99 -pedantic -Werror -Wall -Wextra).
 * Linked against libsabre.so, it also checks that the C ABI resolves and reports this version. */
#include <sabre/sabre.h>

#include <stdio.h>

/* A user shading callback (SBR_SHADING_USER) in C. */
static sbrv3 shade_grey(const sbr_shade_input* in, void* user_data)
{
    sbrv3 c = {0.5f, 0.5f, 0.5f};
    (void)user_data;
    c.X = (float)(in->Depth & 1u);
    return c;
}

int main(void)
{
    sbr_scene_desc desc = {0};
    sbr_box box = {{0, 0, 0}, 8};
    sbr_ray ray = {{0, 0, 0}, {1, 0, 0}, 0.0, 0.0};
    sbr_render_options options = {SBR_SHADING_USER, 0.0, 1, {0, 0, 0}, {0, 0, 0}, 0, 1, {0.5f, 0.5f, 0.5f}, shade_grey, NULL};
    sbr_palette_entry entry = {{0.6f, 0.6f, 0.6f}, 1.0f, 0.0f, {0, 0, 0}, 0};
    sbr_change_info changes = {0};
    sbr_result result = SBR_OK;
    uint32_t version = SBR_GetVersion();
    /* The Channels section: declarations reach the descs through their struct tags. */
    sbr_channel_desc channel = {"material", SBR_CHANNEL_U8, 1, SBR_REDUCE_MODE, {{0}}};
    sbr_value_sampler channel_sampler = {NULL, NULL};
    sbr_voxel_list_desc list = {0};
    sbr_channel_info channel_info;
    sbr_ray_hit hit = {0};

    desc.MaxDepth = 4;
    desc.Channels = &channel;
    desc.ChannelCount = 1;
    desc.ChannelSamplers = &channel_sampler;
    list.Channels = &channel;
    (void)list;
    channel_info.Builtin = 0;
    (void)channel_info;
    (void)hit.Record;
    (void)box;
    (void)ray;
    (void)options;
    (void)entry;
    (void)changes.PaletteChanged;
    if (version != SABRE_VERSION)
    {
        fprintf(stderr, "c99: header says %d, library says %u\n", SABRE_VERSION, version);
        return 1;
    }
    printf("sabre %u.%u.%u (%s)\n", version / 10000, version / 100 % 100, version % 100,
           SBR_ResultString(result));
    return desc.MaxDepth == 4 ? 0 : 1;
}
