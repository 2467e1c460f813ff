/* Every public header must compile as strict C99 (-std=c99 -pedantic -Werror -Wall -Wextra).
 * Linked against libsabre.so, it also checks that the C ABI resolves and reports this version. */
#include <sabre/sabre.h>

#include <stdio.h>

int main(void)
{
    sbr_scene_desc desc = {0};
    sbr_box box = {{0, 0, 0}, 8};
    sbr_ray ray = {{0, 0, 0}, {1, 0, 0}, 0.0, 0.0};
    sbr_render_options options = {SBR_SHADING_ALBEDO, 0.0, 1, {0, 0, 0}, {0, 0, 0}, 0, 1, {0.5f, 0.5f, 0.5f}};
    sbr_result result = SBR_OK;
    uint32_t version = SBR_GetVersion();

    desc.MaxDepth = 4;
    (void)box;
    (void)ray;
    (void)options;
    if (version != SABRE_VERSION)
    {
        fprintf(stderr, "c99: header says %d, library says %u\n", SABRE_VERSION, version);
        return 1;
    }
    printf("sabre %u.%u.%u (%s)\n", version / 10000, version / 100 % 100, version % 100,
           SBR_ResultString(result));
    return desc.MaxDepth == 4 ? 0 : 1;
}
