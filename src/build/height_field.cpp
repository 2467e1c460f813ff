// The height-field builder: a tile's octree from its columns (build/height_field.h), emitted
// through the same emitter, task split and packer as the sampler build (build/tree_builder.h), so
// that the blocks come out in the same order. Every box is classified from the field's pyramid
// and every leaf's records come from the column and layer tables inline: no sampler calls, no
// packing per leaf. Box coordinates are tile-relative (x, z: columns; y: rows from Y0).
#include "build/height_field.h"
#include "build/tree_builder.h"

namespace sbr {
namespace build {
namespace {

struct ColumnBuilder
{
    const HeightField& F;
    int32_t N; // columns per side
    uint32_t AttrWords;
    Emitter E;
    int32_t LeafSize; // side of the tree's leaves (a power of two; above 1: reduced leaves)
    // Per layer: the colour record Summarise gives a voxel node whose voxels all lie in that layer
    // (its colour sums are n times the layer's colour value plus 0, BuildVoxels, so their mean is
    // that value plus 0 exactly).
    uint32_t LayerMean[HeightField::kMaxLayers] = {};
    // Per layer: the aggregate of a full box of side 2 in it (LeafRecord's).
    Aggregate FullPair[HeightField::kMaxLayers] = {};
    // The layers' tops, past the last layer the largest row (Layer counts the tops at or below a row).
    int64_t Tops[HeightField::kMaxLayers - 1] = {};

    void Prepare()
    {
        for (uint32_t K = 0; K + 1 < HeightField::kMaxLayers; ++K) Tops[K] = K + 1 < F.Layers ? F.LayerTop[K] : INT64_MAX;
        for (uint32_t K = 0; K < F.Layers; ++K)
        {
            const sbrv3& Q = F.LayerColourValue[K];
            LayerMean[K] = SBR_PackColour(sbrv3{float(double(Q.X) + 0.0), float(double(Q.Y) + 0.0), float(double(Q.Z) + 0.0)});
            FullPair[K] = BoxAggregate(8.0, Q, F.EnclosedValue);
        }
    }

    // The layer of row Y (LayerTop ascending: the number of tops at or below Y).
    uint32_t Layer(int64_t Y) const
    {
        static_assert(HeightField::kMaxLayers == 4, "Layer counts three tops");
        return uint32_t(Y >= Tops[0]) + uint32_t(Y >= Tops[1]) + uint32_t(Y >= Tops[2]);
    }

    // Class of a box of side S at world row Yw whose columns' max height is Hi and min exposure
    // start Lo (the rule of HeightField).
    sbr_shape_class Classify(int64_t Yw, int64_t S, int32_t Hi, int32_t Lo) const
    {
        if (Yw + S <= F.Floor || Yw >= Hi) return SBR_SHAPE_EMPTY;
        if (Yw >= F.Floor && Yw + S <= Lo && Layer(Yw) == Layer(Yw + S - 1)) return SBR_SHAPE_FULL;
        return SBR_SHAPE_PARTIAL;
    }

    void Square(int32_t I, int32_t J, uint32_t L, int32_t& Hi, int32_t& Lo) const
    {
        const size_t K = F.LevelAt[L] + size_t(J >> L) * size_t(N >> L) + size_t(I >> L);
        Hi = F.MaxHeight[K];
        Lo = F.MinExposed[K];
    }

    sbr_shape_class RootClass(sbr_box B) const
    {
        int32_t Hi, Lo;
        Square(B.Min.X, B.Min.Z, HighBit32(uint32_t(B.Size)), Hi, Lo);
        return Classify(F.Y0 + B.Min.Y, B.Size, Hi, Lo);
    }

    // The occupied and full children of box (X, Y, Z, S); single voxels are occupied below their
    // column's height and never reported full (they are leaves anyway).
    void Classify8(int32_t X, int32_t Y, int32_t Z, int32_t S, uint8_t& Occ, uint8_t& Full) const
    {
        const int32_t H = S / 2;
        const int64_t Yw = F.Y0 + Y;
        uint32_t O = 0, Fl = 0;
        if (H == 1)
        {
            const int32_t* Col = F.MaxHeight + size_t(Z) * size_t(N) + size_t(X);
            const int32_t Hs[4] = {Col[0], Col[1], Col[N], Col[N + 1]};
            for (uint32_t Q = 0; Q < 4; ++Q)
                for (uint32_t DY = 0; DY < 2; ++DY)
                {
                    const int64_t V = Yw + DY;
                    O |= uint32_t(V >= F.Floor && V < Hs[Q]) << ((Q & 1) | DY << 1 | (Q >> 1) << 2);
                }
            Occ = uint8_t(O);
            Full = 0;
            return;
        }
        // Classify's terms that depend on the row only, once for the two rows of children.
        const uint32_t L = HighBit32(uint32_t(H));
        int64_t Y0[2], Y1[2];
        bool Below[2], OneLayer[2];
        for (uint32_t DY = 0; DY < 2; ++DY)
        {
            Y0[DY] = Yw + int64_t(DY) * H;
            Y1[DY] = Y0[DY] + H;
            Below[DY] = Y1[DY] <= F.Floor;
            OneLayer[DY] = Y0[DY] >= F.Floor && Layer(Y0[DY]) == Layer(Y1[DY] - 1);
        }
        for (uint32_t Q = 0; Q < 4; ++Q)
        {
            int32_t Hi, Lo;
            Square(X + int32_t(Q & 1) * H, Z + int32_t(Q >> 1) * H, L, Hi, Lo);
            for (uint32_t DY = 0; DY < 2; ++DY)
            {
                const uint32_t Oct = (Q & 1) | DY << 1 | (Q >> 1) << 2;
                const bool Empty = Below[DY] || Y0[DY] >= Hi;
                O |= uint32_t(!Empty) << Oct;
                Fl |= uint32_t(!Empty && OneLayer[DY] && Y1[DY] <= Lo) << Oct;
            }
        }
        Occ = uint8_t(O);
        Full = uint8_t(Fl);
    }

    // The records of leaf box (X, Y, Z, S) and its aggregate: what the sampler build's packing of
    // the samplers' values gives (the field's tables hold those packed words and their values).
    void LeafRecord(int32_t X, int32_t Y, int32_t Z, int32_t S, uint32_t& Col, uint32_t& Nrm, Aggregate& A) const
    {
        const double W = double(S) * double(S) * double(S);
        const int64_t Yw = F.Y0 + Y;
        const uint32_t K = Layer(Yw);
        Col = F.LayerColour[K];
        const sbrv3 QC = F.LayerColourValue[K];
        Nrm = F.Enclosed;
        sbrv3 QN = F.EnclosedValue;
        if (S == 1)
        {
            const ColumnLeaf& C = F.Columns[size_t(Z) * size_t(N) + size_t(X)];
            if (Yw >= C.ExposedFrom)
            {
                Nrm = C.Packed;
                QN = C.Value;
            }
        }
        A = BoxAggregate(W, QC, QN);
    }

    // The aggregate of W voxels of colour QC and normal QN (each where the scene has it).
    Aggregate BoxAggregate(double W, const sbrv3& QC, const sbrv3& QN) const
    {
        Aggregate A = Aggregate::Zero();
        A.W = W;
        if (E.HasColour) { A.C[0] = W * QC.X; A.C[1] = W * QC.Y; A.C[2] = W * QC.Z; }
        if (E.HasNormal) { A.N[0] = W * QN.X; A.N[1] = W * QN.Y; A.N[2] = W * QN.Z; }
        return A;
    }

    // A node just above the voxels (box (X, Y, Z) of side 2): its occupied voxels, their records
    // and its aggregate from its four columns, in octant order (as Finish with LeafRecord gives
    // them: a voxel's aggregate is its values times 1). ToWords: the records go to Words as
    // PushSiblings lays them out (each record's colour, then normal, where the scene has them),
    // not to Out.Col and Out.Nrm.
    template <bool Attrs, bool ToWords = false>
    bool BuildVoxels(int32_t X, int32_t Y, int32_t Z, NodeOut<Attrs>& Out, uint32_t* Words = nullptr) const
    {
        const int64_t Yw = F.Y0 + Y;
        const size_t C0 = size_t(Z) * size_t(N) + size_t(X);
        const size_t Col[4] = {C0, C0 + 1, C0 + size_t(N), C0 + size_t(N) + 1};
        const uint32_t Rows = uint32_t(Yw >= F.Floor) | uint32_t(Yw + 1 >= F.Floor) << 1;
        uint32_t Occ = 0;
        for (uint32_t Q = 0; Q < 4; ++Q)
        {
            const int32_t H = F.MaxHeight[Col[Q]];
            const uint32_t In = (uint32_t(Yw < H) | uint32_t(Yw + 1 < H) << 1) & Rows;
            Occ |= ((In & 1u) | (In >> 1) << 2) << ((Q & 1) | (Q >> 1) << 2); // row y + 1: octant + 2
        }
        if (!Occ) return false;
        Out.Masks = Occ | Occ << 8;
        Out.Child = 0;
        if constexpr (Attrs)
        {
            const uint32_t L[2] = {Layer(Yw), Layer(Yw + 1)};
            // Both rows in one layer (all but the nodes a layer boundary splits): the colour sum of
            // the n <= 8 voxels is n copies of one float's value, exact in a double at every step,
            // so it is n times that value (plus 0: the sum of copies of -0 is +0).
            const bool OneLayer = L[0] == L[1];
            Aggregate T = Aggregate::Zero();
            uint32_t Rank = 0;
            for (uint32_t M = Occ; M; M &= M - 1)
            {
                const uint32_t I = LowBit32(M), DY = I >> 1 & 1u;
                const ColumnLeaf& C = F.Columns[Col[(I & 1) | (I >> 2) << 1]];
                // Exposed or enclosed by index and mask, not by a branch: the exposure start lies
                // anywhere in the node's rows, so a branch would be mispredicted often.
                const uint32_t Exposed = uint32_t(Yw + int64_t(DY) >= C.ExposedFrom), Mask = 0u - Exposed;
                const sbrv3* const Value[2] = {&F.EnclosedValue, &C.Value};
                const uint32_t VCol = F.LayerColour[L[DY]], VNrm = (C.Packed & Mask) | (F.Enclosed & ~Mask);
                if constexpr (ToWords)
                {
                    if (E.HasColour) *Words++ = VCol;
                    if (E.HasNormal) *Words++ = VNrm;
                }
                else
                {
                    Out.Col[Rank] = VCol;
                    Out.Nrm[Rank] = VNrm;
                }
                ++Rank;
                if (E.HasColour && !OneLayer)
                {
                    const sbrv3& QC = F.LayerColourValue[L[DY]];
                    T.C[0] += double(QC.X);
                    T.C[1] += double(QC.Y);
                    T.C[2] += double(QC.Z);
                }
                if (E.HasNormal)
                {
                    const sbrv3& QN = *Value[Exposed];
                    T.N[0] += double(QN.X);
                    T.N[1] += double(QN.Y);
                    T.N[2] += double(QN.Z);
                }
            }
            T.W = double(Rank); // the sum of Rank ones
            if (E.HasColour && OneLayer)
            {
                const sbrv3& QC = F.LayerColourValue[L[0]];
                T.C[0] = T.W * double(QC.X) + 0.0;
                T.C[1] = T.W * double(QC.Y) + 0.0;
                T.C[2] = T.W * double(QC.Z) + 0.0;
            }
            Out.A = T;
        }
        return true;
    }

    void SampleLeaf(const sbr_box& B, uint32_t& Col, uint32_t& Nrm, Aggregate& A, PackMemo&) const
    {
        LeafRecord(B.Min.X, B.Min.Y, B.Min.Z, B.Size, Col, Nrm, A);
    }

    // The aggregate of a box's full-resolution subtree (ReduceBox; voxel nodes directly).
    template <bool Attrs>
    bool Reduce(PackMemo& Memo, int32_t X, int32_t Y, int32_t Z, int32_t S, Aggregate& Out) const
    {
        if (S == 2)
        {
            NodeOut<Attrs> V;
            if (!BuildVoxels<Attrs>(X, Y, Z, V)) return false;
            if constexpr (Attrs) Out = V.A;
            else Out = Aggregate::Zero();
            return true;
        }
        return ReduceBox<Attrs>(*this, Memo, X, Y, Z, S, Out);
    }

    // A full-resolution node of side 4 (box (X, Y, Z)), the commonest node with stored children:
    // Build and Finish for it in one, the same stream contents, records and aggregate. Its
    // children are voxel nodes (BuildVoxels) and full boxes of side 2 (one layer each, the
    // Enclosed normal). Where each row of its children lies in one layer, a voxel node's colour
    // record is its layer's (LayerMean): only the normals are summarised.
    bool BuildAboveVoxels(Stream& St, int32_t X, int32_t Y, int32_t Z, NodeOut<true>& Out) const
    {
        uint8_t Occ8, Full8;
        Classify8(X, Y, Z, 4, Occ8, Full8);
        uint32_t Occ = Occ8;
        if (!Occ) return false;
        const uint32_t Leaf = Full8, NonLeaf = Occ & ~Leaf & 0xFFu;
        // The voxel nodes' records straight into their sibling array's words.
        NodeOut<true> Kids[8];
        uint32_t KidOct[8], Words[8 * 8 * 2];
        uint32_t NK = 0, W = 0, Records = 0;
        const uint32_t RecordWords = uint32_t(E.HasColour) + uint32_t(E.HasNormal);
        for (uint32_t M = NonLeaf; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            if (BuildVoxels<true, true>(X + int32_t(I & 1) * 2, Y + int32_t(I >> 1 & 1) * 2, Z + int32_t(I >> 2) * 2, Kids[NK],
                                        Words + W))
            {
                const uint32_t Cnt = PopCount(Kids[NK].Masks >> 8);
                Records += Cnt;
                W += Cnt * RecordWords;
                KidOct[NK++] = I;
            }
            else
            {
                Occ &= ~(1u << I);
            }
        }
        if (!Occ) return false;
        Out.Masks = (Leaf & 0xFFu) | (Occ << 8);
        Out.Child = 0;
        if (NK)
        {
            Out.Child = E.PushSiblingNodes<true>(St, Kids, NK);
            E.PushSiblingRecords(St, Words, W, Records);
        }
        // The two rows of children (y and y + 2): each one's layer at its bottom and whether its
        // voxel rows share it.
        const int64_t Yw = F.Y0 + Y;
        const uint32_t RowLayer[2] = {Layer(Yw), Layer(Yw + 2)};
        const bool OneLayer = RowLayer[0] == Layer(Yw + 1) && RowLayer[1] == Layer(Yw + 3);
        uint32_t KidCol[8] = {}, KidNrm[8] = {};
        if (OneLayer)
        {
            const Emitter Normals{false, E.HasNormal};
            Normals.SummariseKids(St.Memo, Kids, NK, KidCol, KidNrm);
            if (E.HasColour)
                for (uint32_t K = 0; K < NK; ++K) KidCol[K] = LayerMean[RowLayer[KidOct[K] >> 1 & 1u]];
        }
        else
        {
            E.SummariseKids(St.Memo, Kids, NK, KidCol, KidNrm);
        }
        Aggregate Total = Aggregate::Zero();
        uint32_t Rank = 0, K = 0;
        for (uint32_t M = Occ; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            const Aggregate* A;
            if (Leaf >> I & 1u)
            {
                // LeafRecord of a full box of side 2.
                const uint32_t L = RowLayer[I >> 1 & 1u];
                A = &FullPair[L];
                Out.Col[Rank] = F.LayerColour[L];
                Out.Nrm[Rank] = F.Enclosed;
            }
            else
            {
                while (KidOct[K] != I) ++K;
                A = &Kids[K].A;
                Out.Col[Rank] = KidCol[K];
                Out.Nrm[Rank] = KidNrm[K];
            }
            ++Rank;
            Total.W += A->W;
            for (int C = 0; C < 3; ++C) { Total.C[C] += A->C[C]; Total.N[C] += A->N[C]; }
        }
        Out.A = Total;
        return true;
    }

    // The node of box (X, Y, Z, S), S >= 2, its stored children appended to St (Builder::Build).
    template <bool Attrs>
    bool Build(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, NodeOut<Attrs>& Out) const
    {
        if (S == 2) return BuildVoxels<Attrs>(X, Y, Z, Out);
        if constexpr (Attrs)
            if (S == 4 && LeafSize == 1) return BuildAboveVoxels(St, X, Y, Z, Out);
        uint8_t Occ, Full;
        Classify8(X, Y, Z, S, Occ, Full);
        if (!Occ) return false;
        const int32_t H = S / 2;
        const uint32_t Leaf = (H == 1) ? Occ : Full;
        const uint32_t NonLeaf = Occ & ~Leaf & 0xFFu;
        uint32_t Occupied = Occ;
        NodeOut<Attrs> Kids[8];
        uint32_t KidOct[8];
        uint32_t NK = 0;
        if (H == LeafSize && H > 1) return ReducedNode<Attrs>(*this, St, X, Y, Z, S, Occ, NonLeaf, Out);
        for (uint32_t M = NonLeaf; M; M &= M - 1)
        {
            const uint32_t I = LowBit32(M);
            const bool Got = H == 2 ? BuildVoxels<Attrs>(X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H,
                                                         Z + int32_t(I >> 2) * H, Kids[NK])
                                    : Build<Attrs>(St, X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H, Z + int32_t(I >> 2) * H, H, Kids[NK]);
            if (Got)
                KidOct[NK++] = I;
            else
                Occupied &= ~(1u << I);
        }
        if (!Occupied) return false;
        Finish<Attrs>(St, X, Y, Z, S, Leaf, Occupied, Kids, KidOct, NK, Out);
        return true;
    }

    template <bool Attrs>
    void Finish(Stream& St, int32_t X, int32_t Y, int32_t Z, int32_t S, uint32_t Leaf, uint32_t Occ,
                NodeOut<Attrs>* Kids, const uint32_t* KidOct, uint32_t NK, NodeOut<Attrs>& Out) const
    {
        const int32_t H = S / 2;
        E.template Finish<Attrs>(St, Leaf, Occ, Kids, KidOct, NK, Out,
                                 [&](uint32_t I, uint32_t& Col, uint32_t& Nrm, Aggregate& A) {
                                     LeafRecord(X + int32_t(I & 1) * H, Y + int32_t(I >> 1 & 1) * H,
                                                Z + int32_t(I >> 2) * H, H, Col, Nrm, A);
                                 });
    }
};

} // namespace

double BuildHeightField(sbr_svo& Scene, const HeightField& F, uint32_t LeafLog2, uint32_t Threads, ProgressReporter& Prog)
{
    ColumnBuilder B{F, int32_t(1) << F.Log2, Scene.AttrStride / 4, Emitter{Scene.HasColour, Scene.HasNormal},
                    int32_t(1) << LeafLog2};
    B.Prepare();
    return B.AttrWords ? BuildAll<true>(Scene, B, Threads, Prog) : BuildAll<false>(Scene, B, Threads, Prog);
}

} // namespace build
} // namespace sbr
