// The per-pixel parts that the scene kernel (raycast.comp) and the world kernel (world_raycast.comp)
// share: the camera's uniforms and pixel rays, where a hit enters its cell (the entry voxel, the
// entered face, the shading normal of a tree without normals, the entry point a shadow ray starts
// from), the user shading's common inputs and the built-in full shading's last step. Pasted in
// front of those two kernels only (shaders.cpp).

uniform ivec2 uSize;       // image size in pixels
uniform sbr_vec3 uForward; // camera basis (SBR_LookAt)
uniform sbr_vec3 uRight;
uniform sbr_vec3 uUp;
uniform sbr_real uTanHalf; // tan(FovY / 2)
uniform vec3 uLight;       // unit, towards the light

// The unit camera ray of pixel Px exactly as SBR_LookAt documents it, in the CPU renderer's order.
sbr_vec3 CameraRay(ivec2 Px)
{
    sbr_real W = sbr_real(uSize.x), H = sbr_real(uSize.y);
    sbr_real Sx = (sbr_real(2) * (sbr_real(Px.x) + sbr_real(0.5)) / W - sbr_real(1)) * uTanHalf * W / H;
    sbr_real Sy = (sbr_real(1) - sbr_real(2) * (sbr_real(Px.y) + sbr_real(0.5)) / H) * uTanHalf;
    sbr_vec3 D = sbr_vec3(uForward.x + Sx * uRight.x + Sy * uUp.x, uForward.y + Sx * uRight.y + Sy * uUp.y,
                          uForward.z + Sx * uRight.z + Sy * uUp.z);
    sbr_real Len = sqrt(D.x * D.x + D.y * D.y + D.z * D.z);
    return sbr_vec3(D.x / Len, D.y / Len, D.z / Len);
}

#if SBR_SHADING != 1
// Where hit Hit of ray R in a tree of depth Depth enters its cell (sbr::EntryOf): the entry voxel V,
// the axes whose voxel plane the ray crosses there, and the entered face's outward normal (zero
// where the ray starts in the cell).
struct SbrEntry
{
    ivec3 V;
    bvec3 Crossed;
    ivec3 Face;
};

SbrEntry sbr_hit_entry(int Depth, sbr_tr_ray R, sbr_tr_hit Hit)
{
    SbrEntry E;
    int Size = 1 << Hit.Scale;
    bool CX, CY, CZ;
    E.V.x = sbr_tr_entry_voxel(Depth, R.OX, R.DX, R.IX, R.BX, R.SX, Hit.T, Hit.CX, Size, CX);
    E.V.y = sbr_tr_entry_voxel(Depth, R.OY, R.DY, R.IY, R.BY, R.SY, Hit.T, Hit.CY, Size, CY);
    E.V.z = sbr_tr_entry_voxel(Depth, R.OZ, R.DZ, R.IZ, R.BZ, R.SZ, Hit.T, Hit.CZ, Size, CZ);
    E.Crossed = bvec3(CX, CY, CZ);
    E.Face = ivec3(0);
    ivec3 Cell = ivec3(Hit.CX, Hit.CY, Hit.CZ);
    if (Hit.EntryMask != 0u)
    {
        for (int K = 0; K < 3; ++K)
        {
            if (!E.Crossed[K]) continue;
            bool Mirrored = ((R.Mirror >> uint(K)) & 1u) != 0u;
            if (E.V[K] == (Mirrored ? Cell[K] + Size - 1 : Cell[K]))
            {
                E.Face[K] = Mirrored ? 1 : -1;
                break;
            }
        }
    }
    return E;
}

// The shading normal of a tree that stores none: the entered face, or towards the eye where the ray
// starts in the cell.
vec3 sbr_face_normal(SbrEntry E, sbr_tr_ray R, sbr_tr_hit Hit)
{
    if (Hit.EntryMask != 0u) return vec3(E.Face);
    return -vec3(R.DX, R.DY, R.DZ);
}

// The entry point of E in the tree's frame (voxels), where a shadow ray starts.
sbr_vec3 sbr_entry_point(SbrEntry E, sbr_tr_ray R, sbr_tr_hit Hit)
{
    return sbr_vec3(sbr_tr_entry_coord(R.OX, R.DX, Hit.T, E.Crossed.x, (R.Mirror & 1u) != 0u, E.V.x),
                    sbr_tr_entry_coord(R.OY, R.DY, Hit.T, E.Crossed.y, (R.Mirror & 2u) != 0u, E.V.y),
                    sbr_tr_entry_coord(R.OZ, R.DZ, Hit.T, E.Crossed.z, (R.Mirror & 4u) != 0u, E.V.z));
}

#if SBR_SHADING == 4
// The user shading's inputs both kernels fill alike (the kernel sets Position, Distance, Blk, Rec).
SbrHit sbr_user_hit(SbrEntry E, sbr_tr_ray R, sbr_tr_hit Hit, vec3 N, int Depth)
{
    SbrHit H;
    H.FaceNormal = E.Face;
    H.Dir = vec3(R.DX, R.DY, R.DZ);
    H.Normal = N;
    H.Light = uLight;
    H.Depth = uint(Depth - Hit.Scale);
    H.Blk = 0xFFFFFFFFu;
    H.Rec = 0u;
    return H;
}
#endif

// Full shading's last step (shading.h): the shade level of normal height Ny and Lambert term
// Lambert (0 in shadow), applied to Base plus Emission, packed.
uint sbr_shade_full_pack(vec3 Base, vec3 Emission, float Ny, float Lambert)
{
    float Shade = sbr_shade_level(Ny, Lambert);
    return sbr_shade_pack_colour(sbr_shade_lit(Base.x, Shade, Emission.x), sbr_shade_lit(Base.y, Shade, Emission.y),
                                 sbr_shade_lit(Base.z, Shade, Emission.z));
}
#endif
