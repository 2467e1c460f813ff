// Beam start per 8x8-pixel tile, before raycast.comp (Laine & Karras 2010, section 5.2, made
// conservative as the CPU renderer's BeamBound in src/trace/render_cpu.cpp): one invocation per tile
// searches the octree for the nearest occupied leaf cell that touches the tile's pyramid (the eye
// and the rays of its four corner pixels; every pixel ray of the tile lies inside it) and appends
// the tile with a t just below that cell's distance from the eye to the tile list; a tile no cell
// touches (every ray of it misses) is left out. raycast.comp runs one work group per listed tile
// (an indirect dispatch: the list's count is its group count), so tiles that miss cost nothing
// there: the library clears the images to the miss result first. (On llvmpipe a work group whose
// rays all miss would otherwise still execute every instruction of the kernel under an empty lane
// mask.) Only tiles inside uTileRect run here: the library's bound of the root cube's projection.
// raycast.comp starts each ray there (sbr_tr_ray::TStart): the traversal
// then skips the empty space in front of the surface and, because no occupied cell a ray can stop
// at lies nearer, finds the same first hit as from the eye (src/trace/traverse.h).
//
// The search is depth first with an explicit stack (no heap on a GPU), children in front-to-back
// order from the eye, pruned by the nearest leaf found so far. An occupied cell small against the
// tile's footprint at its distance (uCut2) counts as a leaf: it holds one, so its distance is
// still a bound, and the search ends levels sooner. Margins cover the rounding of the
// kernel's arithmetic (float or double, as the traversal's): the pyramid's planes are widened by
// kSlack x the scene's reach, the bound lowered by kRel of the bound and of the reach.

layout(local_size_x = 64) in;

// The tile list: its first three words are glDispatchComputeIndirect's group counts (the library
// sets them to 0, 1, 1 before the pass).
struct SbrTileEntry { uint Tile; sbr_real Start; };
layout(std430, binding = SBR_BIND_TILES) restrict buffer SbrTilesBuf
{
    uint SbrTileCount, SbrTileGroupsY, SbrTileGroupsZ, SbrTilePad;
    SbrTileEntry SbrTileList[];
};

uniform ivec2 uSize;       // image size in pixels
uniform ivec2 uTiles;      // tiles across and down
uniform ivec4 uTileRect;   // the tiles searched: first tile across and down, count across and down
uniform sbr_vec3 uEye;     // eye, voxel units
uniform sbr_vec3 uForward; // camera basis (SBR_LookAt)
uniform sbr_vec3 uRight;
uniform sbr_vec3 uUp;
uniform sbr_real uTanHalf; // tan(FovY / 2)
uniform int uMaxDepth;
uniform uvec2 uRoot;       // root block, slot
uniform sbr_real uCut2;    // an occupied cell of side h with h^2 < uCut2 * (its distance)^2 counts as a leaf

#if SBR_FP64
const sbr_real kSlack = 1e-9lf, kRel = 1e-9lf;
#else
const sbr_real kSlack = 1e-4, kRel = 1e-5;
#endif

// The (unnormalised) camera ray of pixel (X, Y), as raycast.comp computes it.
sbr_vec3 PixelDir(int X, int Y)
{
    sbr_real W = sbr_real(uSize.x), H = sbr_real(uSize.y);
    sbr_real Sx = (sbr_real(2) * (sbr_real(X) + sbr_real(0.5)) / W - sbr_real(1)) * uTanHalf * W / H;
    sbr_real Sy = (sbr_real(1) - sbr_real(2) * (sbr_real(Y) + sbr_real(0.5)) / H) * uTanHalf;
    return uForward + Sx * uRight + Sy * uUp;
}

// The pyramid's side planes through the eye: inside is dot(N, p - eye) >= 0 (set by main).
sbr_vec3 PlaneN[4] = sbr_vec3[4](sbr_vec3(0), sbr_vec3(0), sbr_vec3(0), sbr_vec3(0));
sbr_real PlaneAbs[4] = sbr_real[4](sbr_real(0), sbr_real(0), sbr_real(0), sbr_real(0));
sbr_real PlaneSlack[4] = sbr_real[4](sbr_real(0), sbr_real(0), sbr_real(0), sbr_real(0));

// Squared distance from the eye to the box [Lo, Lo + Size)^3.
sbr_real BoxNear2(ivec3 Lo, int Size)
{
    sbr_vec3 A = sbr_vec3(Lo) - uEye, B = A + sbr_real(Size);
    sbr_vec3 N = max(max(A, -B), sbr_vec3(0));
    return dot(N, N);
}

// The box lies entirely outside the pyramid (on the outer side of one plane, by the margin).
bool Outside(ivec3 Lo, int Size)
{
    sbr_real H = sbr_real(0.5) * sbr_real(Size);
    sbr_vec3 C = sbr_vec3(Lo) + H - uEye;
    for (int I = 0; I < 4; ++I)
        if (dot(PlaneN[I], C) + H * PlaneAbs[I] < PlaneSlack[I]) return true;
    return false;
}

// The search stack, per level L (a node whose cell has side 2^L): the node, where its children
// are stored (far pointer resolved), its cell's min corner, the next child to visit and the
// octant order (eye side of the cell's mid planes).
uint StNode[SBR_TR_STACK + 1], StBlk[SBR_TR_STACK + 1], StPtr[SBR_TR_STACK + 1];
ivec3 StLo[SBR_TR_STACK + 1];
uint StNext[SBR_TR_STACK + 1], StOrder[SBR_TR_STACK + 1];

void Enter(int L, uint Node, uint Blk, ivec3 Lo)
{
    StNode[L] = Node;
    uint Ptr = (Node & SBR_NODE_CHILD_PTR_MASK) >> SBR_NODE_CHILD_PTR_SHIFT;
    if ((Node & SBR_NODE_FAR_BIT) != 0u && ((Node >> SBR_NODE_OCCUPIED_SHIFT) & ~Node & 0xFFu) != 0u)
    {
        uint FarBlk = sbr_tr_fetch_far_block(0u, Blk, Ptr);
        Ptr = sbr_tr_fetch_far_offset(0u, Blk, Ptr);
        Blk = FarBlk;
    }
    StBlk[L] = Blk;
    StPtr[L] = Ptr;
    StLo[L] = Lo;
    StNext[L] = 0u;
    sbr_vec3 Mid = sbr_vec3(Lo) + sbr_real(1 << (L - 1));
    StOrder[L] = (uEye.x >= Mid.x ? 1u : 0u) | (uEye.y >= Mid.y ? 2u : 0u) | (uEye.z >= Mid.z ? 4u : 0u);
}

void main()
{
    // Each run of 8 invocations (llvmpipe's SIMD width) takes a 4x2 block of tiles, in rows of
    // blocks over the rectangle: neighbouring pyramids visit similar nodes.
    uint I = gl_GlobalInvocationID.x, Lane = I & 7u, Block = I >> 3u;
    uint BlocksX = (uint(uTileRect.z) + 3u) / 4u;
    int TX = uTileRect.x + int((Block % BlocksX) * 4u + (Lane & 3u));
    int TY = uTileRect.y + int((Block / BlocksX) * 2u + (Lane >> 2u));
    if (TX >= uTileRect.x + uTileRect.z || TY >= uTileRect.y + uTileRect.w) return;
    int X0 = TX * 8, Y0 = TY * 8;
    int X1 = min(X0 + 7, uSize.x - 1), Y1 = min(Y0 + 7, uSize.y - 1);
    sbr_vec3 C[4] = sbr_vec3[4](PixelDir(X0, Y0), PixelDir(X1, Y0), PixelDir(X1, Y1), PixelDir(X0, Y1));
    sbr_vec3 Mid = C[0] + C[1] + C[2] + C[3];
    int D = uMaxDepth;
    int RootSide = 1 << D;
    sbr_real Reach = abs(uEye.x) + abs(uEye.y) + abs(uEye.z) + sbr_real(4 * RootSide);
    for (int I = 0; I < 4; ++I)
    {
        sbr_vec3 N = cross(C[I], C[(I + 1) & 3]);
        if (dot(N, Mid) < sbr_real(0)) N = -N;
        PlaneN[I] = N;
        PlaneAbs[I] = abs(N.x) + abs(N.y) + abs(N.z);
        PlaneSlack[I] = -kSlack * Reach * length(N);
    }
    sbr_real Big = SBR_TR_BIG;
    sbr_real Best2 = Big;
    uint Root = sbr_tr_fetch_node(0u, uRoot.x, uRoot.y);
    if ((Root & SBR_NODE_OCCUPIED_MASK) != 0u && !Outside(ivec3(0), RootSide))
    {
        int L = D;
        Enter(L, Root, uRoot.x, ivec3(0));
        while (true)
        {
            if (StNext[L] == 8u)
            {
                if (L == D) break;
                L += 1;
                continue;
            }
            uint Oct = StNext[L] ^ StOrder[L];
            StNext[L] += 1u;
            uint P = StNode[L];
            if (((P >> SBR_NODE_OCCUPIED_SHIFT) >> Oct & 1u) == 0u) continue;
            int Half = 1 << (L - 1);
            ivec3 Lo = StLo[L] + ivec3(int(Oct & 1u), int((Oct >> 1u) & 1u), int((Oct >> 2u) & 1u)) * Half;
            sbr_real Near2 = BoxNear2(Lo, Half);
            if (Near2 >= Best2 || Outside(Lo, Half)) continue;
            if ((P >> Oct & 1u) != 0u || sbr_real(Half) * sbr_real(Half) < uCut2 * Near2)
            {
                Best2 = Near2;
                continue;
            }
            uint NonLeaf = (P >> SBR_NODE_OCCUPIED_SHIFT) & ~P & 0xFFu;
            uint Slot = StPtr[L] + uint(bitCount(NonLeaf & ((1u << Oct) - 1u)));
            uint Blk = StBlk[L];
            L -= 1;
            Enter(L, sbr_tr_fetch_node(0u, Blk, Slot), Blk, Lo);
        }
    }
    if (Best2 < Big)
    {
        sbr_real B = sqrt(Best2);
        uint At = atomicAdd(SbrTileCount, 1u);
        SbrTileList[At].Tile = uint(TY) * uint(uTiles.x) + uint(TX);
        SbrTileList[At].Start = max(sbr_real(0), B - kRel * (B + Reach));
    }
}
