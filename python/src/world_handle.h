// The handle behind sabre.World and sabre.WorldCamera: a world made one call at a time (a lock per
// world, waited for with the GIL released), the set of open worlds that sabre's atexit hook closes,
// a Python generator whose first error is raised by the next call, and the 64-bit coordinate
// arguments the world's calls share. The calls themselves are bound in world.cpp.
#pragma once

#include "binding.h"

namespace sabre_py {

// sbr_world_camera: the eye as a 64-bit voxel plus an offset, a view direction and the image size.
struct WorldCamera
{
    sbr_world_camera C{};
};

WorldCamera MakeCamera(const py::object& Eye, const py::object& Direction, const py::object& Up, double FovY, int W,
                       int H, const py::object& Offset);

// Three Python ints as a 64-bit voxel (ValueError beyond int64), and back.
sbr_lvec3 LVec3Arg(const py::handle& V, const char* Name);
py::tuple LTuple(const sbr_lvec3& V);

// (N, 3) int64 coordinates (other integer arrays are converted) and their sbr_lvec3 view.
py::array_t<int64_t, py::array::c_style> LCoords(const py::handle& H, const char* Name);
const sbr_lvec3* LPtr(const py::array_t<int64_t, py::array::c_style>& A);

// A Python generator: shape(x, y, z, size) and optionally colour(...) and normal(...) (CallShape,
// CallData) and a value function per user channel (Values[K] of user channel K, None: the
// channel's default; called as the others, its result checked by ValueArg against Types[K] and
// Components[K]). The first exception a callable raises is kept in CB (the box then reads as empty
// and later boxes are not sampled) and raised by the next call on the world.
struct PyGenerator
{
    py::object Shape, Colour, Normal;
    std::vector<py::object> Values;
    std::vector<std::string> Names;
    std::vector<sbr_channel_type> Types;
    std::vector<uint32_t> Components;
    Callbacks CB;
};

struct WorldError
{
    sbr_result Code;
    std::string Message;
    sbr_lvec3 Tile;
};

class World
{
public:
    World() = default;
    World(const World&) = delete;
    World& operator=(const World&) = delete;
    ~World();

    // Creates the world from D (its generator already set), with the GIL released.
    void Create(sbr_world_desc D, const std::string& Store, bool CreateStore);

    // Runs Fn(world) with the world's lock and the GIL released; then raises a generator's error,
    // else checks the result.
    template <typename F>
    void Run(F&& Fn)
    {
        sbr_result R;
        {
            py::gil_scoped_release NoGil;
            std::lock_guard<std::mutex> L(Lock_);
            if (!W_) throw py::value_error("sabre: the world is closed");
            R = Fn(W_);
        }
        RaiseGenerator();
        Check(R);
    }

    void Close();
    // Closes without raising (the atexit hook).
    void CloseQuietly();
    bool Closed() const { return W_ == nullptr; }
    // For readers that need no lock (statistics: any thread, any time).
    const sbr_world* Handle() const
    {
        if (!W_) throw py::value_error("sabre: the world is closed");
        return W_;
    }

    // The failures reported through the world's error callback since the last take, as dicts.
    py::list TakeErrors();
    // The world's channel table (SBR_GetWorldChannels, read at creation; names found by
    // SBR_FindWorldChannel).
    const ChannelTableArg& Table() const { return Table_; }

    std::unique_ptr<PyGenerator> Gen_;
    sbr_terrain_params Terrain_{};

private:
    static void ErrorThunk(sbr_result Result, const char* Message, sbr_lvec3 Tile, void* U);
    // With the GIL held: raises the generator's first exception once; later calls find the world
    // marked failed and raise RuntimeError instead.
    void RaiseGenerator();

    sbr_world* W_ = nullptr;
    ChannelTableArg Table_;
    std::mutex Lock_;
    std::mutex ErrorsLock_;
    std::vector<WorldError> Errors_;
};

using WorldPtr = std::shared_ptr<World>;

// sabre.World(...): the generator by name or as Python callables, the description's fields, the
// camera, the store and the user channels (declarations, and value functions with a Python shape
// function).
WorldPtr CreateWorld(const py::object& Generator, const py::object& Colour, const py::object& Normal,
                     const std::string& Name, const std::string& Parameters, const py::dict& Terrain, uint32_t TileLog2,
                     double VoxelSize, int64_t MinTileY, uint32_t TileLayers, uint32_t Workers, uint64_t Budget,
                     double ViewDistance, double FullDetail, double LodPixels, uint32_t Coarsest,
                     const py::object& Camera, double UpdateBudgetMs, const py::object& Store, bool CreateStore,
                     const py::object& Channels, const py::object& Reductions, const py::object& Defaults,
                     const py::object& Values);

// Closes every open world quietly (sabre's atexit hook: their workers may need the GIL to stop).
void CloseOpenWorlds();

} // namespace sabre_py
