// SVO construction from client samplers (sbr_shape_sampler, sbr_data_sampler).
//
// The tree is built top-down by classifying the 8 children of each partial box, but emitted
// bottom-up: a node's sibling array is written after its children's subtrees, so a box the
// shape sampler called PARTIAL that turns out to hold nothing is pruned before it is stored.
// The result is a depth-first (post-order) stream of sibling arrays. Subtrees below a fixed
// level are built in parallel into private streams, which are then packed into fixed-size
// blocks (a sibling array never straddles two blocks) with near or far child pointers.
#include "core/bits.h"
#include "core/error.h"
#include "core/progress.h"
#include "build/build_internal.h"
#include "build/height_field.h"
#include "build/tree_builder.h"
#include "build/channel_fill.h"
#include "build/sampler_kernels.h"

#include <cmath>
#include <cstdio>
#include <type_traits>

namespace sbr {
namespace {
using namespace build;

// How the builder classifies children: through the sampler's function pointers, or, for the
// built-in sphere samplers, by calling their kernels inline (no indirect call per node).
enum class Kernel
{
    Generic,
    ThinShell,
    SolidSphere
};

template <Kernel K>
struct Builder
{
    const sbr_svo* Scene;
    sbr_shape_sampler Shape;
    sbr_data_sampler Colour, Normal;
    uint32_t MaxDepth;
    uint32_t AttrWords; // 0, 1 or 2 (colour and/or normal)
    Emitter E;
    // Side of the built tree's leaves in sampler voxels (a power of two): above 1, a box of this
    // side is a leaf whose record is the reduction of its full-resolution subtree (see Reduce).
    int32_t LeafSize = 1;

    void Classify8(int32_t X, int32_t Y, int32_t Z, int32_t S, uint8_t& Occ, uint8_t& Full) const
    {
        if constexpr (K == Kernel::ThinShell)
        {
            kernels::ThinShellChildren(*static_cast<const sbr_sphere_params*>(Shape.UserData), sbr_box{{X, Y, Z}, S}, Occ, Full);
            return;
        }
        if constexpr (K == Kernel::SolidSphere)
        {
            kernels::SolidSphereChildren(*static_cast<const sbr_sphere_params*>(Shape.UserData), sbr_box{{X, Y, Z}, S}, Occ,
                                         Full);
            return;
        }
        if (Shape.ChildrenFn)
        {
            Occ = 0;
            Full = 0;
            Shape.ChildrenFn(sbr_box{{X, Y, Z}, S}, Scene, Shape.UserData, &Occ, &Full);
            Full &= Occ;
            return;
        }
        int32_t H = S / 2;
        uint32_t O = 0, F = 0;
        for (uint32_t I = 0; I < 8; ++I)
        {
            sbr_box B{{X + (int32_t(I & 1) * H), Y + (int32_t(I >> 1 & 1) * H), Z + (int32_t(I >> 2) * H)}, H};
            sbr_shape_class C = Shape.SamplerFn(B, Scene, Shape.UserData);
            if (C == SBR_SHAPE_PARTIAL) O |= 1u << I;
            if (C == SBR_SHAPE_FULL) { O |= 1u << I; F |= 1u << I; }
        }
        Occ = uint8_t(O);
        Full = uint8_t(F);
    }

    // Attributes of a leaf box; also its aggregate contribution.
    void SampleLeaf(const sbr_box& B, uint32_t& Col, uint32_t& Nrm, Aggregate& A, PackMemo& Memo) const
    {
        double W = double(B.Size) * double(B.Size) * double(B.Size);
        A = Aggregate::Zero();
        A.W = W;
        if (Colour.SamplerFn)
        {
            const PackMemo::Slot& P = Memo.PackColour(Colour.SamplerFn(B, Scene, Colour.UserData));
            Col = P.Packed;
            A.C[0] = W * P.Quantised.X; A.C[1] = W * P.Quantised.Y; A.C[2] = W * P.Quantised.Z;
        }
        if (Normal.SamplerFn)
        {
            const PackMemo::Slot& P = Memo.PackNormal(Normal.SamplerFn(B, Scene, Normal.UserData));
            Nrm = P.Packed;
            A.N[0] = W * P.Quantised.X; A.N[1] = W * P.Quantised.Y; A.N[2] = W * P.Quantised.Z;
        }
    }

    template <bool Attrs>
    bool Reduce(PackMemo& Memo, int32_t X, int32_t Y, int32_t Z, int32_t S, Aggregate& Out) const
    {
        return ReduceBox<Attrs>(*this, Memo, X, Y, Z, S, Out);
    }

    // Builds the node covering box (X, Y, Z, S), S >= 2. Returns false when nothing inside is
    // occupied. The node's children (if any) are appended to St; the node itself is returned in
    // Out for its parent to store.
    template <bool Attrs>
    bool Build(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, NodeOut<Attrs>& Out) const
    {
        uint8_t Occ, Full;
        Classify8(X, Y, Z, S, Occ, Full);
        if (!Occ) return false;
        int32_t H = S / 2;
        uint32_t Leaf = (H == 1) ? Occ : Full;
        uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        NodeOut<Attrs> Kids[8];
        uint32_t KidOct[8];
        uint32_t NK = 0;
        if (H == LeafSize && H > 1) return ReducedNode<Attrs>(*this, St, X, Y, Z, S, Occ, NonLeaf, Out);
        if (!Attrs && H == 2)
        {
            // Children just above the voxels: classify their voxels here instead of recursing
            // (most nodes of a tree are at this level).
            for (uint32_t M = NonLeaf; M; M &= M - 1)
            {
                uint32_t I = LowBit32(M);
                uint8_t VOcc, VFull;
                Classify8(X + int32_t(I & 1) * 2, Y + int32_t(I >> 1 & 1) * 2, Z + int32_t(I >> 2) * 2, 2, VOcc, VFull);
                if (VOcc)
                {
                    Kids[NK].Masks = uint32_t(VOcc) | uint32_t(VOcc) << 8;
                    Kids[NK].Child = 0;
                    KidOct[NK++] = I;
                }
                else
                {
                    Occ &= ~(1u << I);
                }
            }
            if (!Occ) return false;
            Finish<Attrs>(St, X, Y, Z, S, Leaf, Occ, Kids, KidOct, NK, Out);
            return true;
        }
        for (uint32_t M = NonLeaf; M; M &= M - 1)
        {
            uint32_t I = LowBit32(M);
            if (Build<Attrs>(St, X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H,
                             Kids[NK]))
                KidOct[NK++] = I;
            else
                Occ &= ~(1u << I);
        }
        if (!Occ) return false;
        Finish<Attrs>(St, X, Y, Z, S, Leaf, Occ, Kids, KidOct, NK, Out);
        return true;
    }

    template <bool Attrs>
    void Finish(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, uint32_t Leaf, uint32_t Occ,
                NodeOut<Attrs>* Kids, const uint32_t* KidOct, uint32_t NK, NodeOut<Attrs>& Out) const
    {
        int32_t H = S / 2;
        E.template Finish<Attrs>(St, Leaf, Occ, Kids, KidOct, NK, Out,
                                 [&](uint32_t I, uint32_t& Col, uint32_t& Nrm, Aggregate& A) {
                                     sbr_box B{{X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H}, H};
                                     SampleLeaf(B, Col, Nrm, A, St.Memo);
                                 });
    }
    void Summarise(const Aggregate& A, uint32_t& Col, uint32_t& Nrm) const { E.Summarise(A, Col, Nrm); }
    sbr_shape_class RootClass(sbr_box B) const { return Shape.SamplerFn(B, Scene, Shape.UserData); }
};

// Levels probed for the memory estimate, and the depth from which a build is probed (shallower
// builds are small enough to be stopped by the budget as they go).
constexpr uint32_t kProbeLevel = 7;
constexpr uint32_t kProbeFromDepth = 12;

// A lower bound on the bytes a build of a built-in (surface) sampler holds, from a probe of its top
// levels with the sampler's own classification: the P partial boxes at kProbeLevel, of side S
// voxels, hold a surface of about S^2 each; a surface of area A meets at least A / sqrt(3) voxels,
// each a leaf record (AttrStride bytes) and an eighth of a node word at least. (Built-in scenes hold
// two to six times that when finished, more while they are built.)
template <typename BuilderT>
double EstimateSurfaceBytes(const BuilderT& B, uint32_t MaxDepth, uint32_t AttrStride)
{
    const int32_t RootSize = int32_t(1) << MaxDepth;
    if (B.Shape.SamplerFn(sbr_box{{0, 0, 0}, RootSize}, B.Scene, B.Shape.UserData) != SBR_SHAPE_PARTIAL) return 0;
    const int32_t ProbeSize = RootSize >> kProbeLevel;
    uint64_t Partial = 0;
    struct Probe
    {
        const BuilderT& B;
        int32_t ProbeSize;
        uint64_t& Partial;
        void Run(int32_t X, int32_t Y, int32_t Z, int32_t S)
        {
            uint8_t Occ, Full;
            B.Classify8(X, Y, Z, S, Occ, Full);
            const int32_t H = S / 2;
            for (uint32_t M = uint32_t(Occ & ~Full) & 0xFFu; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M);
                if (H == ProbeSize) ++Partial;
                else Run(X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H);
            }
        }
    } P{B, ProbeSize, Partial};
    P.Run(0, 0, 0, RootSize);
    const double Side = double(ProbeSize);
    return double(Partial) * Side * Side / 1.7320508075688772 * (double(AttrStride) + 0.5);
}

// SBR_CreateScene once its arguments are checked; throws OverBudget past the budget. LeafLog2 > 0:
// the tree of P (depth Desc->MaxDepth - LeafLog2) holds leaves of 2^LeafLog2 sampler voxels, each
// the reduction of the full-resolution subtree there (Builder::Reduce).
sbr_result Build(const sbr_scene_desc* Desc, const SceneParams& P, Budget& Bud, sbr_svo** OutScene, uint32_t LeafLog2 = 0,
                 const build::HeightField* Field = nullptr, double* OutVoxels = nullptr)
{
    if (Desc->MaxDepth >= sbr::kProbeFromDepth && sbr::IsBuiltInShape(Desc->Shape))
    {
        const uint32_t Stride = 4 * (uint32_t(P.HasColour) + uint32_t(P.HasNormal));
        sbr::Builder<sbr::Kernel::Generic> Probe{nullptr, Desc->Shape, {}, {}, Desc->MaxDepth, 0, {}, 1};
        sbr::CheckEstimate(Bud, sbr::EstimateSurfaceBytes(Probe, Desc->MaxDepth, Stride));
    }
    sbr::SceneOwner Own(sbr::NewScene(P));
    sbr_svo* Scene = Own.S;
    sbr::AttachBudget(*Scene, Bud);
    uint32_t Words = Scene->AttrStride / 4;
    uint32_t Threads = sbr::ThreadCount(Desc->Threads);
    sbr::ProgressReporter Prog{Desc->Progress, Desc->ProgressUserData};
    auto Run = [&](auto KernelTag) {
        constexpr sbr::Kernel K = decltype(KernelTag)::value;
        sbr::Builder<K> B{Scene, Desc->Shape, Desc->Colour, Desc->Normal, Desc->MaxDepth, Words,
                          sbr::build::Emitter{Scene->HasColour, Scene->HasNormal}, int32_t(1) << LeafLog2};
        const double Voxels = Words ? sbr::build::BuildAll<true>(*Scene, B, Threads, Prog)
                                    : sbr::build::BuildAll<false>(*Scene, B, Threads, Prog);
        if (OutVoxels) *OutVoxels = Voxels;
    };
    const auto* Sphere = static_cast<const sbr_sphere_params*>(Desc->Shape.UserData);
    sbr_result Filled = SBR_OK;
    sbr_result R = sbr::RunCancellable("SBR_CreateScene", Prog, [&]() {
        Prog.Report(0.0);
        if (Field)
        {
            const double Voxels = sbr::build::BuildHeightField(*Scene, *Field, LeafLog2, Threads, Prog);
            if (OutVoxels) *OutVoxels = Voxels;
        }
        else if (Desc->Shape.ChildrenFn == sbr::ShellChildrenFn && Sphere && Sphere->Thickness <= 0)
            Run(std::integral_constant<sbr::Kernel, sbr::Kernel::ThinShell>{});
        else if (Desc->Shape.ChildrenFn == sbr::SolidSphereChildrenFn && Sphere)
            Run(std::integral_constant<sbr::Kernel, sbr::Kernel::SolidSphere>{});
        else
            Run(std::integral_constant<sbr::Kernel, sbr::Kernel::Generic>{});
        if (Scene->Channels)
        {
            const sbr::build::SampledValues Leaf(Scene, Desc->ChannelSamplers);
            Filled = sbr::build::FillChannels("SBR_CreateScene", *Scene, Leaf, Threads);
        }
    });
    if (R) return R;
    if (Filled) return Filled;
    sbr::DetachBudget(*Scene);
    *OutScene = Own.Release();
    return SBR_OK;
}

} // namespace

sbr_result CreateReducedScene(const sbr_scene_desc& Desc, uint32_t Level, sbr_svo** OutScene, const build::HeightField* Field,
                              double* OutVoxels)
{
    *OutScene = nullptr;
    if (Level >= Desc.MaxDepth || !Desc.Shape.SamplerFn || Desc.MaxMemoryBytes)
        return Fail(SBR_ERROR_INTERNAL, "CreateReducedScene: level %u of a depth-%u scene (or no sampler, or a memory limit)",
                    Level, Desc.MaxDepth);
    return Guard("CreateReducedScene", [&]() -> sbr_result {
        SceneParams P{Desc.MaxDepth - Level, Desc.ScaleExponent, Desc.Origin, Desc.VoxelSize * std::ldexp(1.0, int(Level)),
                      Desc.Allocator, Desc.Colour.SamplerFn != nullptr, Desc.Normal.SamplerFn != nullptr};
        P.SizedBlocks = true;
        // User channels only at full resolution: their coarse leaves are the reduction of the
        // full tree below them, which a reduced build does not keep (a caller cuts the full scene).
        const PublicChannels Channels(Desc.Channels, Desc.ChannelCount);
        if (Channels.Count && Level)
            return Fail(SBR_ERROR_INTERNAL, "CreateReducedScene: user channels at level %u (cut the full scene instead)", Level);
        Channels.Into(P);
        if (sbr_result R = CheckSceneParams("CreateReducedScene", P)) return R;
        Budget Bud(0);
        return Build(&Desc, P, Bud, OutScene, Level, Field, OutVoxels);
    });
}

} // namespace sbr

extern "C" SBR_API sbr_result SBR_CreateScene(const sbr_scene_desc* Desc, sbr_svo** OutScene)
{
    return sbr::Guard("SBR_CreateScene", [&]() -> sbr_result {
        if (!OutScene) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: OutScene is NULL");
        *OutScene = nullptr;
        if (!Desc) return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: Desc is NULL");
        sbr::SceneParams P{Desc->MaxDepth, Desc->ScaleExponent, Desc->Origin, Desc->VoxelSize, Desc->Allocator,
                           Desc->Colour.SamplerFn != nullptr, Desc->Normal.SamplerFn != nullptr};
        if (Desc->ChannelCount && !Desc->Channels)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: Channels is NULL with ChannelCount %u", Desc->ChannelCount);
        const sbr::PublicChannels Channels(Desc->Channels, Desc->ChannelCount);
        Channels.Into(P);
        if (sbr_result R = sbr::CheckSceneParams("SBR_CreateScene", P)) return R;
        if (!Desc->Shape.SamplerFn)
            return sbr::Fail(SBR_ERROR_NULL_POINTER, "SBR_CreateScene: the shape sampler function is NULL");

        sbr::Budget Bud(Desc->MaxMemoryBytes);
        char What[48];
        std::snprintf(What, sizeof What, "a depth-%u scene", Desc->MaxDepth);
        try
        {
            return sbr::Build(Desc, P, Bud, OutScene);
        }
        catch (const sbr::OverBudget& E)
        {
            char Smaller[96];
            std::snprintf(Smaller, sizeof Smaller, "use a smaller MaxDepth");
            if (E.Estimate && E.Asked > 0)
            {
                // A surface's estimate shrinks four times a level, and a built-in scene peaks at four
                // to twelve times its estimate while it is built.
                const double Peak = 8 * E.Asked;
                const int Fits = int(Desc->MaxDepth) - int(std::ceil(std::log(Peak / double(E.Limit)) / std::log(4.0)));
                if (Fits >= 1) std::snprintf(Smaller, sizeof Smaller, "use a MaxDepth of %d or less", Fits);
            }
            return sbr::BudgetFail("SBR_CreateScene", E, "sbr_scene_desc.MaxMemoryBytes", What, Smaller);
        }
    });
}
