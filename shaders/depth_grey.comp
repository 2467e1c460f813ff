// Depth shading, after raycast.comp: grey levels over the image's depth range by shading.h's rule,
// as the CPU renderer (near 255, far 51, misses the options' miss colour); the library pastes shading.h before this
// file. Pass 0: one invocation per row finds the row's range and folds
// it into SbrStats (positive floats order as their bits). Pass 1: one invocation per pixel.

layout(local_size_x = 64) in;

layout(r32ui, binding = 0) writeonly restrict uniform uimage2D SbrColour;
layout(r32f, binding = 1) readonly restrict uniform image2D SbrDepth;
layout(std430, binding = 0) restrict buffer SbrStatsBuf { uint SbrDepthMinBits; uint SbrDepthMaxBits; };

uniform ivec2 uSize;
uniform int uPass;
uniform uint uMiss; // packed colour of a miss (sbr::ShadingSetup)

void main()
{
    uint I = gl_GlobalInvocationID.x;
    if (uPass == 0)
    {
        if (I >= uint(uSize.y)) return;
        uint Lo = 0xFFFFFFFFu, Hi = 0u;
        for (int X = 0; X < uSize.x; ++X)
        {
            float D = imageLoad(SbrDepth, ivec2(X, int(I))).x;
            if (isinf(D)) continue;
            Lo = min(Lo, floatBitsToUint(D));
            Hi = max(Hi, floatBitsToUint(D));
        }
        if (Hi != 0u)
        {
            atomicMin(SbrDepthMinBits, Lo);
            atomicMax(SbrDepthMaxBits, Hi);
        }
        return;
    }
    if (I >= uint(uSize.x) * uint(uSize.y)) return;
    ivec2 Px = ivec2(int(I % uint(uSize.x)), int(I / uint(uSize.x)));
    float D = imageLoad(SbrDepth, Px).x;
    uint C = uMiss;
    if (!isinf(D))
    {
        float Lo = uintBitsToFloat(SbrDepthMinBits), Hi = uintBitsToFloat(SbrDepthMaxBits);
        float Range = Hi - Lo;
        float X = Range > 0.0 ? (D - Lo) / Range : 0.0;
        uint V = sbr_shade_byte(float(SBR_SHADE_GREY(X)));
        C = V | (V << 8u) | (V << 16u) | 0xFF000000u;
    }
    imageStore(SbrColour, Px, uvec4(C));
}
