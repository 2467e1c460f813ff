// Presents the rendered image: the r32ui texel holds RGBA8 with R in the low byte; the image's row 0
// is its top, the framebuffer's is its bottom.
in vec2 vUv;
layout(location = 0) out vec4 oColour;
layout(binding = 0) uniform usampler2D uImage;

void main()
{
    ivec2 Size = textureSize(uImage, 0);
    ivec2 P = ivec2(min(vUv * vec2(Size), vec2(Size - 1)));
    P.y = Size.y - 1 - P.y;
    uint C = texelFetch(uImage, P, 0).x;
    oColour = vec4(float(C & 0xFFu), float((C >> 8u) & 0xFFu), float((C >> 16u) & 0xFFu), 255.0) / 255.0;
}
