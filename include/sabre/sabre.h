/*
 * Sabre: sparse voxel octree storage, construction, queries and ray casting.
 *
 * The C API of the library. Everything here has C linkage and compiles as C99.
 *
 * Conventions
 * - Every call that can fail returns an sbr_result (SBR_OK = 0) and, on failure, leaves a
 *   readable message for the calling thread in SBR_GetLastError().
 * - Option structs: zero means "default"; each field says what zero means.
 * - Voxel coordinates are integers in [0, 2^MaxDepth) along each axis. World positions are
 *   doubles: World = Origin + Voxel * VoxelSize.
 * - Octants are numbered x = bit 0, y = bit 1, z = bit 2 (0..7, increasing in X, then Y, then Z).
 * - Colours are linear RGB, in every struct and every stored attribute (sbrv3 0..1, or RGBA8 by
 *   SBR_PackColour), as glTF's vertex colours and material factors are. Where a person or a file
 *   speaks sRGB, the library and its tools convert at the edge (SBR_ColourFromSRGB,
 *   SBR_ColourToSRGB): image textures on import, .vox palettes both ways, hex colours and colour
 *   pickers in the CLI and the viewer, and rendered images, whose colours are encoded to sRGB.
 *
 * Thread safety (tests/concurrency_test.cpp, run under ThreadSanitizer in CI)
 * - Any thread, any time (no scene state): SBR_GetLastError (per thread: a failure on one thread
 *   never shows on another), SBR_ResultString, SBR_GetVersion, SBR_MortonEncode/Decode,
 *   SBR_LookAt, SBR_FrameView, SBR_WritePNG (distinct paths), SBR_PackColour/Normal,
 *   SBR_UnpackColour/Normal, SBR_ColourFromSRGB/ToSRGB, SBR_TerrainHeight and the built-in sampler
 *   constructors.
 * - Creating scenes: SBR_CreateScene, SBR_CreateSceneFromVoxels, SBR_CreateEmptyScene and
 *   SBR_ImportGLBFile may run concurrently from any number of threads (each builds its own
 *   scene). Different scenes may then be used from different threads freely.
 * - Readers of one scene may run concurrently with each other, from any number of threads, while
 *   no writer of that scene runs: SBR_GetSceneInfo, SBR_GetSceneStats, SBR_ValidateScene,
 *   SBR_QueryVoxel, SBR_QueryVoxels, SBR_WorldToVoxel, SBR_GetOccupiedBounds, SBR_CastRay,
 *   SBR_GetNearestLeafSlot, SBR_GetNearestFreeSlot, SBR_RenderImageCPU, SBR_GetEditStats,
 *   SBR_GetBlockData, SBR_GetPalette and SBR_CopyRegion (and SBR_PasteRegion of its Source).
 * - Writers of one scene need it to themselves (no other call on that scene at the same time):
 *   SBR_InsertVoxel(At), SBR_DeleteVoxel(At), SBR_InsertVoxels, SBR_DeleteVoxels, SBR_PaintVoxels,
 *   SBR_ApplyBrush, SBR_PasteRegion, SBR_SetEditOptions, SBR_CompactScene(WithOptions),
 *   SBR_SetPalette, SBR_TakeChanges and SBR_DestroyScene.
 * - Samplers passed to SBR_CreateScene may be called from several threads at once (set
 *   sbr_scene_desc.Threads = 1 to avoid that); they must not modify shared state unsynchronised.
 *   Allocator hooks may likewise be called from the library's worker threads at once.
 * - Progress callbacks (sbr_scene_desc.Progress, sbr_voxel_list_desc.Progress,
 *   sbr_import_options.Progress, sbr_compact_options.Progress) are called only from the thread
 *   that made the call, one call at a time.
 */
#ifndef SABRE_SABRE_H
#define SABRE_SABRE_H

#include <stddef.h>
#include <stdint.h>

#define SABRE_VERSION_MAJOR 0
#define SABRE_VERSION_MINOR 1
#define SABRE_VERSION_PATCH 0
/* Encoded as major * 10000 + minor * 100 + patch. */
#define SABRE_VERSION (SABRE_VERSION_MAJOR * 10000 + SABRE_VERSION_MINOR * 100 + SABRE_VERSION_PATCH)

/* Deepest supported tree: 2^20 = 1,048,576 voxels along each axis. */
#define SBR_MAX_DEPTH 20
/* Thread counts above this are clamped to it. */
#define SBR_MAX_THREADS 256
/* Valid range of sbr_scene_desc.ScaleExponent. */
#define SBR_MIN_SCALE_EXPONENT (-64)
#define SBR_MAX_SCALE_EXPONENT 64

#if defined(SBR_STATIC)
#define SBR_API
#elif defined(_WIN32)
#if defined(SBR_BUILDING_LIBRARY)
#define SBR_API __declspec(dllexport)
#else
#define SBR_API __declspec(dllimport)
#endif
#else
#define SBR_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Results and errors
 * ------------------------------------------------------------------------------------------- */
typedef enum sbr_result
{
    SBR_OK = 0,
    SBR_ERROR_INVALID_ARGUMENT = 1, /* a value outside its documented range */
    SBR_ERROR_NULL_POINTER = 2,     /* a required pointer or handle was NULL */
    SBR_ERROR_OUT_OF_MEMORY = 3,    /* an allocation failed; nothing was changed */
    SBR_ERROR_OUT_OF_RANGE = 4,     /* a coordinate outside the scene */
    SBR_ERROR_IO = 5,               /* a file could not be read or written */
    SBR_ERROR_CORRUPT = 6,          /* input data is malformed */
    SBR_ERROR_UNSUPPORTED = 7,      /* valid input that this build cannot handle */
    SBR_ERROR_CANCELLED = 8,        /* a progress callback asked to stop */
    SBR_ERROR_INTERNAL = 9          /* a bug in Sabre: please report it */
} sbr_result;

/* The message of the last failed call on this thread ("" if none). Valid until the next call. */
SBR_API const char* SBR_GetLastError(void);
/* A short constant name for a result code, e.g. "SBR_ERROR_OUT_OF_MEMORY". */
SBR_API const char* SBR_ResultString(sbr_result Result);
/* SABRE_VERSION of the library actually linked. */
SBR_API uint32_t SBR_GetVersion(void);

/* ---------------------------------------------------------------------------------------------
 * Basic types
 * ------------------------------------------------------------------------------------------- */
typedef struct sbrv3 { float X, Y, Z; } sbrv3;           /* colours (0..1) and normals */
typedef struct sbr_dvec3 { double X, Y, Z; } sbr_dvec3;  /* world positions and directions */
typedef struct sbr_ivec3 { int32_t X, Y, Z; } sbr_ivec3; /* voxel coordinates */

/* An axis-aligned cube of voxels: [Min, Min + Size) on each axis, Size a power of two. */
typedef struct sbr_box
{
    sbr_ivec3 Min;
    int32_t Size;
} sbr_box;

/* Opaque scene handle (a sparse voxel octree and its attributes). */
typedef struct sbr_svo sbr_svo;

/* Memory hooks. All memory a scene holds goes through these. Alloc returns NULL on failure;
 * Align is a power of two. Leave both NULL for malloc/free. */
typedef struct sbr_allocator
{
    void* (*Alloc)(size_t Size, size_t Align, void* UserData);
    void (*Free)(void* Ptr, size_t Size, void* UserData);
    void* UserData;
} sbr_allocator;

/* ---------------------------------------------------------------------------------------------
 * Samplers (report section 3.3.1)
 * ------------------------------------------------------------------------------------------- */
typedef enum sbr_shape_class
{
    SBR_SHAPE_EMPTY = 0,   /* no voxel inside the box is occupied */
    SBR_SHAPE_PARTIAL = 1, /* some may be: subdivide (for Size == 1: the voxel is occupied) */
    SBR_SHAPE_FULL = 2     /* every voxel inside is occupied: store one coarse leaf */
} sbr_shape_class;

/* Classify one box. PARTIAL may be conservative: boxes found empty below are pruned. */
typedef sbr_shape_class (*sbr_shape_fn)(sbr_box Box, const sbr_svo* Scene, const void* UserData);
/* Optional, faster: classify the 8 children of Parent at once. Bit i of *OutOccupied is set when
 * child octant i is PARTIAL or FULL, bit i of *OutFull when it is FULL. */
typedef void (*sbr_shape8_fn)(sbr_box Parent, const sbr_svo* Scene, const void* UserData,
                              uint8_t* OutOccupied, uint8_t* OutFull);
/* Attribute for a leaf box (a voxel or a coarse leaf): colour as RGB in 0..1, or a normal. */
typedef sbrv3 (*sbr_data_fn)(sbr_box Box, const sbr_svo* Scene, const void* UserData);

typedef struct sbr_shape_sampler
{
    sbr_shape_fn SamplerFn;    /* required */
    sbr_shape8_fn ChildrenFn;  /* optional; when set it is used instead of SamplerFn below the root */
    const void* UserData;      /* passed through, read-only */
} sbr_shape_sampler;

typedef struct sbr_data_sampler
{
    sbr_data_fn SamplerFn; /* NULL: the scene has no such attribute */
    const void* UserData;
} sbr_data_sampler;

/* ---------------------------------------------------------------------------------------------
 * Scene construction (report listing 4)
 * ------------------------------------------------------------------------------------------- */
/* Progress of a long call (SBR_CreateScene, SBR_CreateSceneFromVoxels, SBR_ImportGLBFile,
 * SBR_CompactSceneWithOptions): Fraction done in 0..1, never decreasing, always from the thread
 * that made the call (never from a worker thread, so calls are serialised), ending with 1.0 on
 * success. Return nonzero to cancel: the call then fails with SBR_ERROR_CANCELLED and creates
 * (or, for compaction, changes) nothing; the return value of the final 1.0 is ignored. */
typedef int (*sbr_progress_fn)(double Fraction, void* UserData);

typedef struct sbr_scene_desc
{
    /* Root side = 2^ScaleExponent world units (0: the unit cube). SBR_MIN/MAX_SCALE_EXPONENT. */
    int32_t ScaleExponent;
    /* Tree depth, 1..SBR_MAX_DEPTH: 2^MaxDepth voxels along each axis. Required. */
    uint32_t MaxDepth;
    sbr_shape_sampler Shape; /* required */
    sbr_data_sampler Colour; /* optional */
    sbr_data_sampler Normal; /* optional */
    /* World position of the corner of voxel (0,0,0) (zero: the world origin). */
    sbr_dvec3 Origin;
    /* World size of one voxel (0: 2^(ScaleExponent - MaxDepth), the report's scale bias). */
    double VoxelSize;
    /* Worker threads for construction (0: all hardware threads; at most SBR_MAX_THREADS). */
    uint32_t Threads;
    sbr_allocator Allocator; /* zero: malloc/free */
    /* Optional (NULL: no reports). Called with 0.0 before sampling, after each subtree task the
     * calling thread finishes (up to 512 of them, with the fraction of all tasks finished so far;
     * trees of depth < 5 are one task), before packing the blocks, and with 1.0 when done. */
    sbr_progress_fn Progress;
    void* ProgressUserData; /* passed to Progress */
    /* Byte budget of the build (0: the machine's available memory): everything the build holds
     * through Allocator (the scene and its working streams) stays within it. A build of a built-in
     * sampler whose estimate (a lower bound) exceeds it is refused before it starts; any build is
     * stopped as soon as it would cross it. Either way SBR_ERROR_OUT_OF_MEMORY, with everything
     * freed and a message naming the budget. The finished scene's later edits are not bounded. */
    uint64_t MaxMemoryBytes;
    /* User channels (section "Channels"): ChannelCount declarations, after the built-in colour
     * and normal in the scene's table. ChannelSamplers: NULL, or ChannelCount samplers (a NULL
     * SamplerFn gives the channel its default), called on every leaf box like Colour. */
    const struct sbr_channel_desc* Channels;
    uint32_t ChannelCount;
    const struct sbr_value_sampler* ChannelSamplers;
} sbr_scene_desc;

/* Build a scene by sampling. On failure *OutScene is NULL; SBR_ERROR_CANCELLED when Progress
 * asked to stop (the samplers are not called again after that call returns, except by worker
 * threads finishing the task they are in). */
SBR_API sbr_result SBR_CreateScene(const sbr_scene_desc* Desc, sbr_svo** OutScene);
/* Free a scene and everything it holds. NULL is ignored. */
SBR_API void SBR_DestroyScene(sbr_svo* Scene);

/* ---------------------------------------------------------------------------------------------
 * Construction from a list of voxels (point clouds, mesh voxelisers, file importers)
 * ------------------------------------------------------------------------------------------- */
/* Morton code of a voxel: bit 3k is bit k of X, bit 3k+1 of Y, bit 3k+2 of Z, so sorting by
 * code visits voxels in the tree's depth-first octant order. Coordinates must be < 2^21. */
SBR_API uint64_t SBR_MortonEncode(sbr_ivec3 Voxel);
SBR_API sbr_ivec3 SBR_MortonDecode(uint64_t Code);

typedef struct sbr_voxel_list_desc
{
    int32_t ScaleExponent;   /* as sbr_scene_desc */
    uint32_t MaxDepth;       /* as sbr_scene_desc; required */
    sbr_dvec3 Origin;        /* as sbr_scene_desc */
    double VoxelSize;        /* as sbr_scene_desc */
    uint32_t Threads;        /* as sbr_scene_desc */
    sbr_allocator Allocator; /* as sbr_scene_desc */
    const uint64_t* Codes;   /* Count Morton codes (SBR_MortonEncode), each < 8^MaxDepth */
    size_t Count;
    const uint32_t* Colours; /* optional: RGBA8 per voxel (SBR_PackColour) */
    const uint32_t* Normals; /* optional: packed normal per voxel (SBR_PackNormal) */
    /* 1: Codes are strictly increasing (no duplicates), checked. 0: the library sorts a copy and
     * keeps the first of any duplicates. */
    uint32_t Sorted;
    /* Optional (NULL: no reports). Called with 0.0 once the codes are checked, with 0.1 once the
     * list is sorted (Sorted = 0) or right after 0.0, after each subtree task the calling thread
     * finishes (the non-empty boxes three levels down: up to 512, at 0.1 + 0.8 x the fraction of
     * tasks finished; trees of depth < 5 are one task), with 0.9 before packing the blocks, and
     * with 1.0 when done. */
    sbr_progress_fn Progress;
    void* ProgressUserData; /* passed to Progress */
    /* Byte budget of the build, as sbr_scene_desc.MaxMemoryBytes (0: the machine's available
     * memory); the list's size gives a lower bound checked before the build (the sorted copy when
     * Sorted = 0, a record per voxel). */
    uint64_t MaxMemoryBytes;
    /* User channels, as sbr_scene_desc. ChannelValues: NULL, or ChannelCount pointers, each NULL
     * (every voxel takes the default) or Count values packed (the channel's value size each), in
     * the order of Codes. Eight sibling voxels merge into a coarse leaf only when every channel is
     * equal. */
    const struct sbr_channel_desc* Channels;
    uint32_t ChannelCount;
    const void* const* ChannelValues;
} sbr_voxel_list_desc;

/* Build a scene holding exactly the listed voxels, with their attributes. Eight full sibling
 * voxels are stored as leaf bits of one node; interior attributes are averaged as for samplers.
 * On failure *OutScene is NULL; SBR_ERROR_CANCELLED when Progress asked to stop. */
SBR_API sbr_result SBR_CreateSceneFromVoxels(const sbr_voxel_list_desc* Desc, sbr_svo** OutScene);

typedef struct sbr_scene_info
{
    uint32_t MaxDepth;
    int32_t ScaleExponent;
    sbr_dvec3 Origin;
    double VoxelSize;
    uint32_t HasColour;
    uint32_t HasNormal;
    uint32_t EntriesPerBlock; /* SVO_ENTRIES_PER_BLOCK this library was built with */
    uint32_t ChannelCount;    /* channels in the table, built-ins included (SBR_GetChannelInfo) */
} sbr_scene_info;
SBR_API sbr_result SBR_GetSceneInfo(const sbr_svo* Scene, sbr_scene_info* OutInfo);

typedef struct sbr_scene_stats
{
    uint64_t Nodes;          /* stored 32-bit nodes (non-leaf occupied octants plus the root) */
    uint64_t Blocks;         /* node blocks */
    uint64_t FarPtrs;        /* far pointers in use */
    uint64_t Leaves;         /* leaf octants (voxels and coarse leaves) */
    uint64_t Voxels;         /* finest-level voxels represented (a coarse leaf counts all) */
    uint64_t GeometryBytes;  /* nodes (whole blocks), far pointer tables, block headers */
    uint64_t AttributeBytes; /* attribute records of every stream and their per-node offsets */
    uint64_t TotalBytes;     /* everything the scene holds, the scene object included */
    uint64_t DirectoryBytes; /* the record offsets' share of AttributeBytes */
    uint64_t UniformBlocks;  /* (block, stream) pairs stored as one value (section "Channels") */
} sbr_scene_stats;
SBR_API sbr_result SBR_GetSceneStats(const sbr_svo* Scene, sbr_scene_stats* OutStats);

/* Check every structural invariant (masks consistent, pointers and far pointers in range, no
 * cycles, attribute runs in range). SBR_ERROR_CORRUPT with a message naming the first problem. */
SBR_API sbr_result SBR_ValidateScene(const sbr_svo* Scene);

/* ---------------------------------------------------------------------------------------------
 * Point queries
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_voxel_info
{
    uint32_t Occupied; /* 1 when the voxel lies in a leaf */
    uint32_t Depth;    /* depth of that leaf (MaxDepth for a single voxel; less for coarse) */
    sbr_box Leaf;      /* the leaf's box, in voxels */
    uint32_t Colour;   /* RGBA8, R in the low byte (0 without colours) */
    sbrv3 Normal;      /* unit normal (zero without normals) */
} sbr_voxel_info;
/* Fails with SBR_ERROR_OUT_OF_RANGE for coordinates outside the scene. */
SBR_API sbr_result SBR_QueryVoxel(const sbr_svo* Scene, sbr_ivec3 Voxel, sbr_voxel_info* OutInfo);
/* The voxel containing a world position (SBR_ERROR_OUT_OF_RANGE outside; NaN is invalid). */
SBR_API sbr_result SBR_WorldToVoxel(const sbr_svo* Scene, sbr_dvec3 Position, sbr_ivec3* OutVoxel);

/* ---------------------------------------------------------------------------------------------
 * Ray casting (Laine & Karras traversal over the node layout)
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_ray
{
    sbr_dvec3 Origin;   /* world */
    sbr_dvec3 Dir;      /* world; need not be normalised, must not be zero */
    double MaxDistance; /* world distance along the normalised direction (0: unlimited) */
    /* Level of detail: stop at a cell whose world size is below LodFactor * distance
     * (e.g. the angle of one pixel). 0: off, always descend to leaves. */
    double LodFactor;
} sbr_ray;

typedef struct sbr_ray_hit
{
    uint32_t Hit;        /* 1 when the ray entered an occupied cell */
    uint32_t Depth;      /* depth of the cell hit (MaxDepth for a voxel) */
    double Distance;     /* world distance from the origin to where the ray enters the cell */
    sbr_box Cell;        /* the cell hit, in voxels */
    sbr_ivec3 Voxel;     /* the finest voxel at the entry point, inside Cell */
    sbr_ivec3 FaceNormal;/* the face entered: one axis -1 or +1; zero if the origin was inside */
    uint32_t Colour;     /* RGBA8 of the cell (0 without colours) */
    sbrv3 Normal;        /* the stored normal (zero without normals) */
    /* The hit cell's record, for SBR_ReadRecord: 0 on a miss and in scenes without channels;
     * valid until the next edit of the scene. */
    uint64_t Record;
} sbr_ray_hit;

SBR_API sbr_result SBR_CastRay(const sbr_svo* Scene, const sbr_ray* Ray, sbr_ray_hit* OutHit);

/* Report section 4.1: the finest voxel the ray hits first (*OutFound = 0 on a miss), and the
 * last empty finest voxel the ray passed through before that hit (*OutFound = 0 when there is
 * none inside the scene, e.g. the ray starts inside a voxel). */
SBR_API sbr_result SBR_GetNearestLeafSlot(const sbr_svo* Scene, sbr_dvec3 Origin, sbr_dvec3 Dir,
                                          uint32_t* OutFound, sbr_ivec3* OutVoxel);
SBR_API sbr_result SBR_GetNearestFreeSlot(const sbr_svo* Scene, sbr_dvec3 Origin, sbr_dvec3 Dir,
                                          uint32_t* OutFound, sbr_ivec3* OutVoxel);

/* ---------------------------------------------------------------------------------------------
 * Edits (report chapter 4): single voxels, brushes, change tracking and compaction
 *
 * Edits are not thread safe: no other call may use the scene while one runs. Each edit is all or
 * nothing: on any failure (bad input, out of memory) the scene is exactly as before the call.
 * Interior attribute records along an edited path are re-derived from their children: the
 * count-weighted mean colour and the normalised count-weighted mean of the child normals.
 * Eight leaf children with the same attributes merge into one coarse leaf, so a scene built by
 * edits has the same nodes as one built by a sampler that reports those boxes as full.
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_empty_scene_desc
{
    int32_t ScaleExponent;   /* as sbr_scene_desc */
    uint32_t MaxDepth;       /* as sbr_scene_desc; required */
    sbr_dvec3 Origin;        /* as sbr_scene_desc */
    double VoxelSize;        /* as sbr_scene_desc */
    uint32_t HasColour;      /* 1: the scene stores colours */
    uint32_t HasNormal;      /* 1: the scene stores normals */
    sbr_allocator Allocator; /* as sbr_scene_desc */
} sbr_empty_scene_desc;
/* A scene holding no voxels, to be filled by edits. */
SBR_API sbr_result SBR_CreateEmptyScene(const sbr_empty_scene_desc* Desc, sbr_svo** OutScene);

typedef struct sbr_voxel_attr
{
    uint32_t Colour; /* RGBA8 (SBR_PackColour); 0: opaque white */
    sbrv3 Normal;    /* zero: derived from the 26 neighbours (pointing away from occupied ones) */
} sbr_voxel_attr;

/* Insert (or overwrite the attributes of) one voxel. Attr may be NULL (defaults). Channels the
 * scene lacks are ignored. SBR_ERROR_OUT_OF_RANGE outside the scene. */
SBR_API sbr_result SBR_InsertVoxel(sbr_svo* Scene, sbr_ivec3 Voxel, const sbr_voxel_attr* Attr);
/* Delete one voxel (a coarse leaf holding it is split). With normals, the occupied face
 * neighbours it exposes get normals derived from their neighbours (see sbr_edit_options).
 * Deleting an empty voxel is not an error. */
SBR_API sbr_result SBR_DeleteVoxel(sbr_svo* Scene, sbr_ivec3 Voxel);
/* The same at a world position (SBR_WorldToVoxel rules; NaN or infinity is invalid). */
SBR_API sbr_result SBR_InsertVoxelAt(sbr_svo* Scene, sbr_dvec3 Position, const sbr_voxel_attr* Attr);
SBR_API sbr_result SBR_DeleteVoxelAt(sbr_svo* Scene, sbr_dvec3 Position);

typedef enum sbr_brush_shape
{
    SBR_BRUSH_SPHERE = 0, /* voxels whose centre lies within Radius of Centre */
    SBR_BRUSH_BOX = 1     /* voxels whose centre c has |c - Centre| <= HalfExtent on every axis */
} sbr_brush_shape;

typedef enum sbr_brush_op
{
    SBR_BRUSH_ADD = 0,    /* fill: every voxel in the shape is occupied, with the brush attributes */
    SBR_BRUSH_REMOVE = 1, /* carve: every voxel in the shape is emptied; with normals, the occupied face
                           * neighbours of the removed voxels get derived normals, as after
                           * SBR_DeleteVoxel (see sbr_edit_options) */
    SBR_BRUSH_PAINT = 2   /* recolour the occupied voxels in the shape (normals are kept) */
} sbr_brush_op;

typedef struct sbr_brush
{
    sbr_brush_shape Shape;
    sbr_brush_op Op;
    sbr_dvec3 Centre;     /* voxel units (voxel (i,j,k) has its centre at i+0.5, j+0.5, k+0.5) */
    double Radius;        /* sphere: > 0 */
    sbr_dvec3 HalfExtent; /* box: each > 0 */
    uint32_t Colour;      /* RGBA8; 0: opaque white */
    sbrv3 Normal;         /* add: zero gives each leaf the shape's outward normal at its centre */
    uint32_t World;       /* 1: Centre, Radius and HalfExtent are in world units */
    /* Channel values (section "Channels"; NULL / 0: none). Add: the listed channels take these
     * values, colour and normal unlisted follow Colour and Normal above, other channels unlisted
     * take their defaults. Paint with ValueCount > 0: writes exactly the listed channels (the
     * others are kept); with ValueCount 0: recolours as above. */
    const struct sbr_channel_value* Values;
    uint32_t ValueCount;
} sbr_brush;

/* Apply a brush in one pass over the octants it touches; covered octants become coarse leaves.
 * *OutVoxelsChanged (optional): voxels whose occupancy changed (add, remove) or that were
 * repainted (paint). Zero or negative sizes and non-finite values are SBR_ERROR_INVALID_ARGUMENT;
 * a brush entirely outside the scene changes nothing. */
SBR_API sbr_result SBR_ApplyBrush(sbr_svo* Scene, const sbr_brush* Brush, uint64_t* OutVoxelsChanged);

typedef struct sbr_edit_options
{
    /* Compact automatically after an edit once the slots orphaned by reallocation exceed this
     * fraction of the used slots (orphaned ones included; and 4096 slots). 0: 0.5; negative, or
     * 1 and more (the orphaned slots never exceed the used ones): never. The compaction runs
     * inside the edit that crosses the threshold and takes time in proportion to the live nodes
     * (2.4M of them: 20-55 ms on the machine of docs/PERFORMANCE.md); editors that cannot afford
     * that pause in a frame can turn it off and call SBR_CompactScene when they choose. */
    double CompactWaste;
    /* 1: deletes and remove brushes leave the normals of the neighbours they expose alone.
     * 0: re-derive them. */
    uint32_t KeepNeighbourNormals;
} sbr_edit_options;
SBR_API sbr_result SBR_SetEditOptions(sbr_svo* Scene, const sbr_edit_options* Options);

/* ---------------------------------------------------------------------------------------------
 * Batch edits: many voxels in one call
 *
 * The library sorts and groups the entries and shares the descents between them, so a batch is
 * far cheaper per voxel than the same single-voxel calls. The result is exactly what those single
 * calls made in array order would leave: for a coordinate given more than once the last entry
 * wins, and derived normals (where the caller gives none) come from the final occupancy. Each
 * call is all or nothing: an entry outside the scene (unless SkipOutOfRange), a NULL array with a
 * nonzero Count, or a failed allocation leaves the scene exactly as it was. Changes are tracked
 * for the GPU copy like any other edit (SBR_TakeChanges). Not thread safe, like every edit.
 * ------------------------------------------------------------------------------------------- */

/* Per-entry attributes for a batch: parallel arrays of Count entries each, any of them NULL.
 * Zero-initialise it: later versions add arrays (user channels) whose NULL means "none given". */
typedef struct sbr_voxel_values
{
    const uint32_t* Colours; /* RGBA8 (SBR_PackColour; 0 reads as opaque white, as for
                                SBR_InsertVoxel); NULL: insert gives opaque white, paint leaves
                                colours as they are */
    const sbrv3* Normals;    /* NULL, or a zero normal in it: derived as for SBR_InsertVoxel
                                (insert); left as they are (paint) */
    /* Channel values (section "Channels"): NULL, or ChannelCount pointers indexed by channel,
     * each NULL (not given) or Count values of that channel packed (ValueBytes each). Insert gives
     * the channels not given their defaults; paint leaves them as they are. ChannelCount may not
     * exceed the scene's channels; a built-in given here (colour and normal come through Colours
     * and Normals), or a non-finite float, is SBR_ERROR_INVALID_ARGUMENT. */
    const void* const* Channels;
    uint32_t ChannelCount;
} sbr_voxel_values;

typedef struct sbr_batch_options
{
    uint32_t Threads;        /* worker threads (0: all hardware threads; at most SBR_MAX_THREADS):
                                SBR_QueryVoxels spreads its entries over them; a large edit
                                sorts its entries on them and, in a scene without attributes,
                                edits disjoint subtrees on them (the voxels are the same as on
                                one thread; where new nodes go may differ) */
    uint32_t SkipOutOfRange; /* 1: entries outside the scene are skipped and counted instead of
                                failing the call */
} sbr_batch_options;

typedef struct sbr_batch_result
{
    uint64_t VoxelsChanged;  /* distinct voxels whose occupancy changed (insert, delete) or whose
                                attributes were rewritten (paint: the occupied ones among the
                                entries, when the scene has an attribute the call gives) */
    uint64_t EntriesSkipped; /* entries skipped under SkipOutOfRange */
} sbr_batch_result;

/* Insert Count voxels (or overwrite their attributes). Values and Options may be NULL; OutResult
 * is optional. On failure the message names the index of the first bad entry. */
SBR_API sbr_result SBR_InsertVoxels(sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count,
                                    const sbr_voxel_values* Values, const sbr_batch_options* Options,
                                    sbr_batch_result* OutResult);
/* Delete Count voxels (empty ones are not an error), exposing neighbours as SBR_DeleteVoxel. */
SBR_API sbr_result SBR_DeleteVoxels(sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count,
                                    const sbr_batch_options* Options, sbr_batch_result* OutResult);
/* Rewrite the given attributes of the occupied voxels among Count entries (empty ones are left
 * empty and not counted); arrays that are NULL leave that attribute alone. */
SBR_API sbr_result SBR_PaintVoxels(sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count,
                                   const sbr_voxel_values* Values, const sbr_batch_options* Options,
                                   sbr_batch_result* OutResult);

/* Outputs of SBR_QueryVoxels: arrays of Count entries each, any of them NULL (not wanted). */
typedef struct sbr_voxel_query_arrays
{
    uint8_t* Occupied; /* 1 when the voxel lies in a leaf */
    uint32_t* Colours; /* RGBA8 as SBR_QueryVoxel (0 when empty or without colours) */
    sbrv3* Normals;    /* as SBR_QueryVoxel (zero when empty or without normals) */
    uint8_t* Depths;   /* depth of the leaf holding the voxel (0 when empty) */
    /* Channel values (section "Channels"): NULL, or ChannelCount pointers indexed by channel,
     * each NULL (not wanted) or room for Count values of that channel packed (ValueBytes each;
     * zero bytes for empty voxels). ChannelCount may not exceed the scene's channels. */
    void* const* Channels;
    uint32_t ChannelCount;
} sbr_voxel_query_arrays;
/* SBR_QueryVoxel for Count coordinates at once. An entry outside the scene fails the call (nothing
 * written), or with SkipOutOfRange reads as empty and is counted. Safe to call from several
 * threads at once on a scene no edit is changing. */
SBR_API sbr_result SBR_QueryVoxels(const sbr_svo* Scene, const sbr_ivec3* Voxels, size_t Count,
                                   const sbr_voxel_query_arrays* Out, const sbr_batch_options* Options,
                                   sbr_batch_result* OutResult);

/* ---------------------------------------------------------------------------------------------
 * Listing voxels: every occupied finest voxel of a scene, for bindings and exporters
 * ------------------------------------------------------------------------------------------- */
/* Outputs of SBR_GetVoxels: arrays of Capacity entries each, any of them NULL (not wanted). */
typedef struct sbr_voxel_list_out
{
    sbr_ivec3* Voxels; /* voxel coordinates */
    uint32_t* Colours; /* RGBA8 as SBR_QueryVoxel (0 without colours) */
    sbrv3* Normals;    /* as SBR_QueryVoxel (zero without normals) */
} sbr_voxel_list_out;
/* Sets *OutCount to the scene's finest voxels (sbr_scene_stats.Voxels: a coarse leaf counts all
 * of its voxels) and, unless Out is NULL or all its arrays are, writes them in increasing Morton
 * code (SBR_MortonEncode) with the attributes SBR_QueryVoxel gives them. Capacity below the count
 * is SBR_ERROR_INVALID_ARGUMENT (nothing written). Inserting the list into an empty scene with the
 * same attributes (SBR_InsertVoxels) gives a scene whose list is the same. A reader. */
SBR_API sbr_result SBR_GetVoxels(const sbr_svo* Scene, const sbr_voxel_list_out* Out, size_t Capacity,
                                 size_t* OutCount);

/* ---------------------------------------------------------------------------------------------
 * Regions: copy a box of voxels into a scene of its own, paste a scene into another
 * ------------------------------------------------------------------------------------------- */
/* A new scene holding the voxels and attributes of the box [Min, Max] (inclusive voxel
 * coordinates of Scene, any size and position, clipped to the scene): voxel Min of Scene (once
 * clipped) is voxel (0,0,0) of *OutRegion, whose depth is the least that holds the box, whose
 * voxel size, attribute set and allocator are Scene's, whose origin is where Min lies in Scene's
 * world, and which remembers the box's extent (the region a replace-paste overwrites; kept by
 * edits and compaction, not by scene files: a saved region loads as its whole cube). Octants
 * that line up with Scene's are copied as whole subtrees. SBR_ERROR_INVALID_ARGUMENT when Min
 * is above Max on an axis, SBR_ERROR_OUT_OF_RANGE when the box meets no voxel of Scene. The
 * copy has Scene's palette. Scene is only read. */
SBR_API sbr_result SBR_CopyRegion(const sbr_svo* Scene, sbr_ivec3 Min, sbr_ivec3 Max, sbr_svo** OutRegion);

typedef enum sbr_paste_mode
{
    SBR_PASTE_REPLACE = 0,  /* every voxel of the source's extent takes the source's state (empty
                               ones included) */
    SBR_PASTE_UNION = 1,    /* the source's occupied voxels are inserted, with their attributes */
    SBR_PASTE_SUBTRACT = 2  /* the source's occupied voxels are deleted from the destination */
} sbr_paste_mode;

typedef struct sbr_paste_result
{
    uint64_t VoxelsChanged; /* voxels whose occupancy or attributes changed */
    uint32_t Clipped;       /* 1: part of the source fell outside the destination and was dropped */
} sbr_paste_result;

/* Paste Source into Scene with Source's voxel (0,0,0) at Scene's voxel Offset (any integer
 * offset, in voxels: the two scenes' voxel sizes and origins are not consulted; what falls
 * outside Scene is clipped). Source's extent is the one SBR_CopyRegion gave it (a scene not made
 * by it: its whole cube). Attributes Source lacks get Scene's defaults (colour white, as
 * SBR_InsertVoxel gives without one; normal +Y); those Scene lacks are dropped. Octants that line
 * up are compared and, where they differ, copied as whole subtrees. Scene keeps its palette.
 * Where the paste removes voxels (replace, subtract) in a scene that keeps exposed normals
 * (sbr_edit_options), their occupied face neighbours get derived normals as after a remove
 * brush, except, for a replace, those inside the pasted extent (they take Source's). Coarse
 * leaves merge as after single edits. All or nothing, changes tracked. Source must not be
 * Scene. OutResult is optional. */
SBR_API sbr_result SBR_PasteRegion(sbr_svo* Scene, const sbr_svo* Source, sbr_ivec3 Offset,
                                   sbr_paste_mode Mode, sbr_paste_result* OutResult);

/* Re-pack the tree into as few blocks as a fresh build of the same voxels uses, dropping every
 * orphaned slot; what the tree represents is unchanged. Every block counts as changed after.
 * All or nothing: on failure (out of memory) the scene is exactly as it was. */
SBR_API sbr_result SBR_CompactScene(sbr_svo* Scene);

typedef struct sbr_compact_options
{
    /* Optional (NULL: no reports). Called with 0.0 first, with the fraction of the tree's live
     * node slots copied so far every 1/256 of them (at least 1024 slots apart), and with 1.0 when
     * done. Compaction copies the tree before it frees the old one, so a cancel leaves the scene
     * exactly as it was (nodes, blocks, statistics and pending changes); the 1.0 comes after the
     * scene is compacted (too late to cancel). Automatic compaction after edits reports nothing. */
    sbr_progress_fn Progress;
    void* ProgressUserData; /* passed to Progress */
} sbr_compact_options;

/* SBR_CompactScene with options (NULL: as SBR_CompactScene). SBR_ERROR_CANCELLED when Progress
 * asked to stop. */
SBR_API sbr_result SBR_CompactSceneWithOptions(sbr_svo* Scene, const sbr_compact_options* Options);

typedef struct sbr_edit_stats
{
    uint64_t UsedSlots;     /* node slots below each block's NextFreeSlot, summed */
    uint64_t WastedSlots;   /* of those, orphaned by reallocation (free for reuse) */
    uint64_t WastedFarPtrs; /* orphaned far pointers */
    uint64_t WastedRecords; /* orphaned attribute records */
    uint64_t Compactions;   /* explicit and automatic, since creation */
    uint64_t ChangedBlocks; /* blocks with changes not yet taken */
} sbr_edit_stats;
SBR_API sbr_result SBR_GetEditStats(const sbr_svo* Scene, sbr_edit_stats* OutStats);

/* Change tracking for a GPU copy: per block, the ranges written since the last take. A block
 * keeps up to 16 disjoint ranges per array (nodes, far pointers, records; the two nearest merge
 * when a write would make more), so the bytes to send follow what the edits wrote, not the span
 * between their first and last write. A block is listed once per range, in increasing order:
 * its i-th entry holds the i-th node range, the i-th far pointer range and the i-th record range
 * (an empty [0, 0) where that array has fewer). A block with no range left (all clipped) still
 * has one entry. Callers that only want the blocks may treat repeated Block values as one. */
typedef struct sbr_block_change
{
    uint32_t Block;
    uint32_t NodeBegin, NodeEnd;     /* node slots [Begin, End): Entries (and AttrBase) */
    uint32_t FarPtrBegin, FarPtrEnd; /* far pointer table entries */
    uint32_t AttrBegin, AttrEnd;     /* bytes of the attribute records */
} sbr_block_change;

typedef struct sbr_change_info
{
    uint32_t Blocks;        /* blocks the scene has now (new ones are listed as changed) */
    uint32_t RootBlock, RootSlot;
    uint32_t RootChanged;   /* the root's place or the scene-wide attributes changed */
    uint32_t Relaid;        /* a compaction replaced every block (all are listed, whole) */
    uint64_t ChangedBlocks; /* entries in the list (blocks with several ranges count once per range) */
    uint64_t Bytes;         /* bytes the listed ranges cover (nodes and offsets, far pointers, records) */
    uint32_t PaletteChanged; /* SBR_SetPalette changed an entry since the palette was last taken
                                (no block lists it); taken with the list, by a call with Out
                                (Capacity may be 0 when the list is empty) */
    uint32_t UserRanges;     /* 1: the scene has user channels, whose record ranges sbr_block_change
                                does not hold (SBR_TakeBlockRanges lists them) */
} sbr_change_info;
/* With Out == NULL, only fills *OutInfo. Otherwise writes the ChangedBlocks entries to Out (which
 * must hold them: SBR_ERROR_INVALID_ARGUMENT otherwise, nothing taken) and clears them. */
SBR_API sbr_result SBR_TakeChanges(sbr_svo* Scene, sbr_block_change* Out, size_t Capacity, sbr_change_info* OutInfo);

/* Read-only view of one block, as a GPU upload copies it (valid until the next edit; AttrBase of a
 * block not yet edited is a per-thread copy, valid until this thread's next call). */
typedef struct sbr_block_data
{
    const uint32_t* Nodes;      /* NodeCount node words (svo_layout.h) */
    uint32_t NodeCount;
    const uint32_t* FarPtrs;    /* FarPtrCount pairs {block, slot} */
    uint32_t FarPtrCount;
    const uint32_t* AttrBase;   /* NodeCount first-record indices (NULL without attributes) */
    const uint8_t* AttrRecords; /* AttrBytes bytes */
    uint64_t AttrBytes;
} sbr_block_data;
SBR_API sbr_result SBR_GetBlockData(const sbr_svo* Scene, uint32_t Block, sbr_block_data* OutData);

/* ---------------------------------------------------------------------------------------------
 * Channels: named, typed voxel attributes (docs/design/attributes.md)
 *
 * A scene has an ordered table of at most SBR_MAX_CHANNELS channels: the built-in colour (u8 x 4,
 * RGBA8) and normal (u32, SBR_PackNormal) first where present, then the user channels declared
 * at creation (sbr_scene_desc / sbr_voxel_list_desc .Channels). A channel's value is Components
 * numbers of its type, packed (ValueBytes bytes, at most 16; f16 numbers are IEEE binary16 bit
 * patterns). Every leaf and every interior octant a ray can stop at holds a value; an interior
 * value is its children's by the channel's reduction:
 *   MEAN  voxel-weighted mean per component (integers round half up, floats to nearest even);
 *   MODE  (integer types) the value covering the most voxels, ties to the smaller value;
 *   MIN / MAX per component; ANY (integer types) bitwise OR.
 * Eight equal values reduce to that value under every reduction. A block whose records of a user
 * channel are all equal stores that one value (sbr_channel_info.UniformBlocks).
 *
 * Declarations are refused (SBR_ERROR_INVALID_ARGUMENT, naming Channels[i] and the rule) for a
 * bad name ([A-Za-z_][A-Za-z0-9_]*, 1..31 bytes; "colour" and "normal" are reserved), a duplicate
 * name, an unknown type or reduction, more than 4 components, MODE or ANY on a float type, more
 * than SBR_MAX_CHANNELS channels with the built-ins, a "material" channel other than u8 x 1, and a
 * non-finite float default. A non-finite float sampled or given for a voxel is refused too.
 *
 * Edits (single voxels, brushes, batches: the Values arguments below), compaction, queries and
 * region copies handle every channel. A copied region has its source's channel table; a paste
 * matches channels by name (the destination's default where the source lacks a channel, the
 * source's others dropped; same-named channels of another type, size or reduction are
 * SBR_ERROR_INVALID_ARGUMENT). CPU renders shade them with
 * the built-in colour and normal, except that a "material" channel takes the base colour from the
 * palette (below); SBR_SHADING_USER's callback reads any channel (SBR_ReadRecord).
 * GPU render data holds every channel (one channel heap, the same bindings whatever the count)
 * and shades as the CPU does, the palette included (an update after SBR_SetPalette sends only
 * the palette).
 * ------------------------------------------------------------------------------------------- */
#define SBR_MAX_CHANNELS 32
typedef enum sbr_channel_type
{
    SBR_CHANNEL_U8 = 1,
    SBR_CHANNEL_U16 = 2,
    SBR_CHANNEL_U32 = 3,
    SBR_CHANNEL_F16 = 4,
    SBR_CHANNEL_F32 = 5
} sbr_channel_type;
typedef enum sbr_reduction
{
    SBR_REDUCE_MEAN = 0,
    SBR_REDUCE_MODE = 1,
    SBR_REDUCE_MIN = 2,
    SBR_REDUCE_MAX = 3,
    SBR_REDUCE_ANY = 4
} sbr_reduction;
/* One value of any channel: its ValueBytes bytes first, the rest zero in outputs. */
typedef union sbr_value
{
    uint8_t U8[16];
    uint16_t U16[8];
    uint32_t U32[4];
    float F32[4];
} sbr_value;
typedef struct sbr_channel_desc
{
    const char* Name;
    sbr_channel_type Type;
    uint32_t Components;     /* 1..4 (0: 1) */
    sbr_reduction Reduction;
    sbr_value Default;       /* the value of voxels nobody gave one; its first ValueBytes bytes */
} sbr_channel_desc;
/* A channel's value on a leaf box; OutValue is zeroed before the call. */
typedef void (*sbr_value_fn)(sbr_box Box, const sbr_svo* Scene, const void* UserData, sbr_value* OutValue);
typedef struct sbr_value_sampler
{
    sbr_value_fn SamplerFn;
    const void* UserData;
} sbr_value_sampler;

typedef struct sbr_channel_info
{
    char Name[32];
    sbr_channel_type Type;
    uint32_t Components;
    sbr_reduction Reduction; /* the built-ins report MEAN (their own rules: mean colour, normalised normal) */
    sbr_value Default;       /* colour: opaque white; normal: 0 (derived from the neighbours) */
    uint32_t Builtin;        /* 1 for colour and normal */
    uint32_t ValueBytes;
    uint64_t Bytes;          /* the channel's stream bytes (the built-ins share stream 0) */
    uint64_t UniformBlocks;  /* blocks whose stream holds one value */
} sbr_channel_info;
/* Channel is an index into the table, below sbr_scene_info.ChannelCount (else SBR_ERROR_OUT_OF_RANGE). */
SBR_API sbr_result SBR_GetChannelInfo(const sbr_svo* Scene, uint32_t Channel, sbr_channel_info* OutInfo);
/* The index of the channel called Name; SBR_ERROR_INVALID_ARGUMENT when there is none. */
SBR_API sbr_result SBR_FindChannel(const sbr_svo* Scene, const char* Name, uint32_t* OutChannel);
/* SBR_QueryVoxel, plus every channel's value of the voxel's leaf, by index: OutValues holds
 * Capacity entries (>= sbr_scene_info.ChannelCount, else SBR_ERROR_INVALID_ARGUMENT; NULL with
 * Capacity 0 reads none). Empty voxels read as zero. OutInfo is optional. */
SBR_API sbr_result SBR_QueryVoxelValues(const sbr_svo* Scene, sbr_ivec3 Voxel, sbr_voxel_info* OutInfo,
                                        sbr_value* OutValues, uint32_t Capacity);
/* The value of one channel at a record sbr_ray_hit.Record gave (SBR_ERROR_OUT_OF_RANGE for a
 * record the scene does not hold). */
SBR_API sbr_result SBR_ReadRecord(const sbr_svo* Scene, uint64_t Record, uint32_t Channel, sbr_value* OutValue);
/* f16 channel values are IEEE binary16 bit patterns: SBR_HalfFromFloat rounds to nearest, ties to
 * even (past 65,520 to infinity), as the library's own reductions do; SBR_FloatFromHalf is exact. */
SBR_API uint16_t SBR_HalfFromFloat(float Value);
SBR_API float SBR_FloatFromHalf(uint16_t Half);

/* Edits of channel values. A sbr_channel_value names a channel by index (below
 * sbr_scene_info.ChannelCount, else SBR_ERROR_OUT_OF_RANGE) and gives its value (its first
 * ValueBytes bytes; the built-in colour as RGBA8, the normal as SBR_PackNormal). A channel listed
 * twice, or a non-finite float, is SBR_ERROR_INVALID_ARGUMENT; nothing changes then.
 * SBR_InsertVoxelValues: as SBR_InsertVoxel, the listed channels taking the values given, colour
 * and normal unlisted following SBR_InsertVoxel's rules (opaque white, a derived normal), every
 * other channel its default. SBR_PaintVoxelValues: writes the listed channels of an occupied
 * voxel and keeps the others (an empty voxel stays empty). Interior values follow each
 * channel's reduction; a block's uniform stream holds a value per record from the first write
 * of a different value (sbr_channel_info.UniformBlocks). Every edit is all or nothing. */
typedef struct sbr_channel_value
{
    uint32_t Channel;
    sbr_value Value;
} sbr_channel_value;
SBR_API sbr_result SBR_InsertVoxelValues(sbr_svo* Scene, sbr_ivec3 Voxel, const sbr_channel_value* Values, uint32_t Count);
SBR_API sbr_result SBR_PaintVoxelValues(sbr_svo* Scene, sbr_ivec3 Voxel, const sbr_channel_value* Values, uint32_t Count);
/* A user channel added to the table's end (its index in *OutChannel, optional): every voxel and
 * record holds Desc->Default, each block storing it once (uniform) until a different value is
 * written. Refused as a declaration at creation is. SBR_RemoveChannel drops user channel Channel
 * (a built-in: SBR_ERROR_INVALID_ARGUMENT); the later channels' indices move down by one. */
SBR_API sbr_result SBR_AddChannel(sbr_svo* Scene, const sbr_channel_desc* Desc, uint32_t* OutChannel);
SBR_API sbr_result SBR_RemoveChannel(sbr_svo* Scene, uint32_t Channel);

/* The material palette. Every scene has SBR_PALETTE_SIZE entries, each by default albedo 0.6 grey
 * (what scenes without colours show), roughness 1, metalness 0, emission 0, user 0. In a scene
 * with a "material" channel, full and albedo shading take the base colour from
 * palette[material].Albedo instead of the colour channel, and full shading adds the entry's
 * Emission after lighting: base x (ambient + key light x Lambert) + emission. Roughness,
 * metalness and User are for user shading (SBR_SHADING_USER).
 * SBR_SetPalette writes entries [First, First + Count) (a writer of the scene; SBR_GetPalette is a
 * reader). It changes no block: the next SBR_TakeChanges reports PaletteChanged (when an entry
 * changed) and lists no block for it. Refused, with nothing written: First + Count past
 * SBR_PALETTE_SIZE (SBR_ERROR_OUT_OF_RANGE), a NULL Entries / OutEntries with Count > 0, and
 * (SBR_ERROR_INVALID_ARGUMENT, naming the entry and field) a non-finite value, an albedo,
 * roughness or metalness component outside [0, 1], or a negative emission. Count 0 does nothing.
 * SBR_CopyRegion copies the palette; compaction keeps it. */
#define SBR_PALETTE_SIZE 256
typedef struct sbr_palette_entry
{
    sbrv3 Albedo;    /* linear RGB 0..1 */
    float Roughness; /* 0..1 */
    float Metalness; /* 0..1 */
    sbrv3 Emission;  /* linear RGB, >= 0 (no upper bound), added after lighting */
    uint32_t User;   /* free for user shading */
} sbr_palette_entry;
SBR_API sbr_result SBR_SetPalette(sbr_svo* Scene, uint32_t First, uint32_t Count, const sbr_palette_entry* Entries);
SBR_API sbr_result SBR_GetPalette(const sbr_svo* Scene, uint32_t First, uint32_t Count, sbr_palette_entry* OutEntries);

/* ---------------------------------------------------------------------------------------------
 * Images (CPU ray caster)
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_view_data
{
    sbr_dvec3 Position; /* eye, world */
    sbr_dvec3 Forward;  /* unit view direction */
    sbr_dvec3 Right;    /* unit, perpendicular to Forward */
    sbr_dvec3 Up;       /* unit, Right x Forward */
    double FovY;        /* vertical field of view in radians (0: 60 degrees) */
    uint32_t Width, Height;
} sbr_view_data;

/* Fill the orientation of a view from an eye, a target and an up vector (f = normalize(target -
 * eye), r = normalize(f x up), u = r x f). Pixel (px, py), py = 0 at the top, looks along
 * normalize(f + sx r + sy u) with sx = (2(px+0.5)/W - 1) tan(FovY/2) W/H and
 * sy = (1 - 2(py+0.5)/H) tan(FovY/2). */
SBR_API sbr_result SBR_LookAt(sbr_view_data* View, sbr_dvec3 Eye, sbr_dvec3 Target, sbr_dvec3 Up);

/* The tight box of the occupied voxels: each end along each axis is the outermost occupied
 * voxel there (coarse leaves count with all their voxels). The walk follows the extreme octants
 * of the tree, so it costs far less than visiting every leaf. */
typedef struct sbr_occupied_bounds
{
    uint32_t Empty;     /* 1: no voxel is occupied (the other fields are zero) */
    sbr_ivec3 VoxelMin; /* the lowest occupied voxel coordinate along each axis */
    sbr_ivec3 VoxelMax; /* the highest, inclusive */
    sbr_dvec3 Min, Max; /* world: Origin + VoxelMin * VoxelSize and Origin + (VoxelMax + 1) * VoxelSize */
} sbr_occupied_bounds;
SBR_API sbr_result SBR_GetOccupiedBounds(const sbr_svo* Scene, sbr_occupied_bounds* OutBounds);

/* Place a view's camera so that the world box [Min, Max] fills it: the view looks along Direction
 * (need not be normalised) with Up as SBR_LookAt's up vector, and the eye is the nearest point
 * from which all eight corners of the box project inside the centre Fill of the image's width and
 * height (Fill in (0, 1]; 0: 0.9). The box then spans exactly Fill of the width or the height
 * (whichever binds) and is centred along both. View's Width, Height and FovY (0: 60 degrees) are
 * read; Position, Forward, Right and Up are set. On failure View is unchanged. */
SBR_API sbr_result SBR_FrameView(sbr_view_data* View, sbr_dvec3 Min, sbr_dvec3 Max, sbr_dvec3 Direction,
                                 sbr_dvec3 Up, double Fill);

/* Full and albedo shading of a scene with a "material" channel take the base colour from the
 * palette instead of the colour channel, and full shading adds the entry's emission (section
 * "Channels", SBR_SetPalette). */
typedef enum sbr_shading
{
    SBR_SHADING_FULL = 0,    /* colour x (sky/ground hemisphere ambient + key light x Lambert),
                                encoded to sRGB; sky colour on a miss */
    SBR_SHADING_DEPTH = 1,   /* grey by distance: near bright, far dark, misses black */
    SBR_SHADING_NORMALS = 2, /* the stored (or face) normal as RGB (N x 0.5 + 0.5, not encoded) */
    SBR_SHADING_ALBEDO = 3,  /* the stored colour, unlit, encoded to sRGB; sky colour on a miss */
    SBR_SHADING_USER = 4     /* the CPU renderer calls sbr_render_options.ShadeFn per hit (which
                                must be set) and encodes its linear RGB to sRGB; sky colour on a
                                miss; no shadow rays. The GPU renderer runs the shader of
                                SBR_SetRenderShader instead (SBR_ERROR_INVALID_ARGUMENT without
                                one). In a world render the callback's Scene is the hit tile's
                                scene at its resident level, Position in world units relative to
                                the eye tile's corner */
} sbr_shading;
/* What SBR_SHADING_USER's callback gets for a primary hit. */
typedef struct sbr_shade_input
{
    const sbr_svo* Scene;  /* the scene rendered (the callback may read it: SBR_ReadRecord,
                              SBR_GetPalette, SBR_CastRay, ...; never write it) */
    uint64_t Record;       /* the hit cell's record for SBR_ReadRecord (0 in scenes without
                              records), as sbr_ray_hit.Record */
    sbr_dvec3 Position;    /* world point where the ray enters the cell */
    sbr_dvec3 Dir;         /* unit ray direction */
    double Distance;       /* world distance from the eye */
    sbr_ivec3 FaceNormal;  /* the face entered (zero if the eye is inside the cell) */
    sbrv3 Normal;          /* the stored normal, else the face normal (towards the eye inside) */
    sbrv3 Light;           /* unit direction towards the key light */
    uint32_t Depth;        /* depth of the cell (MaxDepth for a voxel) */
} sbr_shade_input;
/* Returns the hit's linear RGB (clamped to [0, 1] when encoded). Called from the renderer's
 * worker threads, several at once: it must be thread-safe. */
typedef sbrv3 (*sbr_shade_fn)(const sbr_shade_input* In, void* UserData);

typedef struct sbr_render_options
{
    sbr_shading Shading;
    double LodPixels;    /* stop at cells smaller than this many pixels (0: off) */
    uint32_t Threads;    /* 0: all hardware threads */
    sbrv3 LightDir;      /* direction towards the key light, world axes, any length (zero: a
                            default from above, (0.35, 1, 0.25)) */
    sbrv3 SkyColour;     /* miss colour for full and albedo shading, linear RGB (zero: a default
                            sky blue, sRGB (0.53, 0.72, 0.92)) */
    uint32_t Shadows;    /* 1: cast a shadow ray per hit */
    uint32_t HasBackground; /* 1: every miss, in every shading mode, shows Background instead of
                               the sky or black (0: as without) */
    sbrv3 Background;    /* linear RGB 0..1 (SBR_ColourFromSRGB of a colour given in sRGB), with
                            HasBackground; finite */
    sbr_shade_fn ShadeFn; /* SBR_SHADING_USER's callback (CPU renderer; ignored by other modes) */
    void* ShadeUserData;  /* passed to ShadeFn */
} sbr_render_options;

typedef struct sbr_render_stats
{
    uint64_t Rays;
    uint64_t Hits;
    double DepthMin, DepthMax, DepthMean; /* over hits, world units */
    double WallMs;
} sbr_render_stats;

/* Render Width x Height RGBA8 pixels (row 0 at the top) into OutRGBA (4 * W * H bytes).
 * OutDepth (optional, W * H floats) receives the hit distance, +infinity on a miss.
 * OutStats is optional. */
SBR_API sbr_result SBR_RenderImageCPU(const sbr_svo* Scene, const sbr_view_data* View,
                                      const sbr_render_options* Options, uint8_t* OutRGBA,
                                      float* OutDepth, sbr_render_stats* OutStats);

/* Write RGBA8 pixels as a PNG file. */
SBR_API sbr_result SBR_WritePNG(const char* Path, const uint8_t* RGBA, uint32_t Width, uint32_t Height);

/* ---------------------------------------------------------------------------------------------
 * Mesh import (report chapter 5): glTF 2.0 meshes voxelised into a scene
 * ------------------------------------------------------------------------------------------- */
typedef enum sbr_import_flags
{
    SBR_IMPORT_SOLID = 1,     /* also fill the inside: every voxel whose centre is inside by the
                                 parity of the mesh's crossings of the vertical (+Z) line below
                                 it (exact predicates: shared edges count once). Meant for closed
                                 meshes; a voxel column the mesh crosses an odd number of times
                                 (a hole) is left hollow. Inside voxels take the base colour
                                 factor of the material of the crossing below them and the
                                 normal +Y; wholly inside regions become coarse leaves */
    SBR_IMPORT_NO_COLOUR = 2, /* store no colours */
    SBR_IMPORT_NO_NORMAL = 4, /* store no normals */
    SBR_IMPORT_BOUNDS = 8,    /* the grid spans the bounding cube of BoundsMin..BoundsMax instead
                                 of the mesh's; surface outside it is dropped */
    SBR_IMPORT_MATERIAL = 16  /* a "material" channel (u8, MODE; section "Channels"): per voxel the
                                 glTF material index whose triangles touching the voxel have the
                                 largest summed area (ties to the smaller index); primitives
                                 without a material take the index after the file's materials;
                                 inside voxels (SBR_IMPORT_SOLID) the material of the crossing
                                 below them. The palette gets entry i from glTF material i (albedo
                                 = base colour factor x the mean of its base colour texture,
                                 linear; roughness, metalness and emissive factors, emission times
                                 KHR_materials_emissive_strength), then the default material.
                                 A used index past 255 is SBR_ERROR_UNSUPPORTED */
} sbr_import_flags;

typedef struct sbr_import_stats
{
    uint64_t Triangles;           /* triangles of the default scene (instances counted per node) */
    uint64_t DegenerateTriangles; /* zero-area triangles among them, skipped */
    uint64_t Vertices;            /* vertices of all primitive instances */
    uint64_t Pairs;               /* voxel-triangle overlaps found */
    uint64_t Voxels;              /* distinct voxels stored (solid: inside ones too, a coarse
                                     leaf counting all its voxels) */
    sbr_dvec3 BoundsMin, BoundsMax; /* world bounds of the triangles */
    double LoadMs, VoxeliseMs, BuildMs; /* file read and parse; voxelisation; SVO construction */
    uint64_t Entries;             /* voxel-list entries built from (solid: a coarse cell is one) */
    uint64_t OpenColumns;         /* solid: voxel columns crossed an odd number of times (holes),
                                     left hollow; 0 for a closed mesh */
    uint32_t Warnings;            /* sbr_import_warning bits: the import succeeded, but the result
                                     is probably not what was meant (WarningText says why) */
    sbr_dvec3 CoreMin, CoreMax;   /* the box of the central 99% of the triangle corners along each
                                     axis (the 0.5% nearest each end left out; zero with
                                     SBR_IMPORT_BOUNDS); with SBR_IMPORT_OUTLIERS set, a bounds
                                     box that clips the few far vertices (SBR_IMPORT_BOUNDS) */
    char WarningText[512];        /* the warnings as one NUL-terminated line ("" without any) */
} sbr_import_stats;

typedef enum sbr_import_warning
{
    SBR_IMPORT_OUTLIERS = 1 /* the mesh's bounds are over 16 times the largest side of CoreMin..
                               CoreMax: a few far vertices shrink the rest of the model in the
                               grid. Importing again with SBR_IMPORT_BOUNDS and BoundsMin/BoundsMax
                               around the part wanted (e.g. CoreMin..CoreMax) clips them */
} sbr_import_warning;

typedef struct sbr_import_options
{
    uint32_t Flags;                 /* sbr_import_flags (0: surface, colours and normals) */
    sbr_dvec3 BoundsMin, BoundsMax; /* world box, with SBR_IMPORT_BOUNDS */
    uint32_t Threads;               /* 0: all hardware threads */
    uint64_t MaxVoxels;             /* refuse larger results (0: 2^28) */
    uint64_t MaxTriangles;          /* refuse larger meshes (0: 2^26) */
    uint32_t MaxImageSide;          /* refuse larger textures (0: 16384 pixels; and at most 2^26
                                       pixels in all), checked before decoding */
    sbr_progress_fn Progress;       /* optional */
    void* ProgressUserData;
    sbr_allocator Allocator;        /* for the scene (zero: malloc/free) */
    sbr_import_stats* OutStats;     /* optional: filled on success */
    uint32_t AllowOutsideURIs;      /* 0: a .gltf may read only files inside its own folder (buffer
                                       and image URIs that are absolute, escape with "..", or are
                                       symbolic links resolving outside are refused with
                                       SBR_ERROR_IO; data: URIs are always allowed). Nonzero: any
                                       path the process can read, relative ones from the folder */
    uint64_t MaxMemoryBytes;        /* byte budget of the voxel lists and the scene the import builds
                                       (0: the machine's available memory), as sbr_scene_desc's;
                                       the mesh's area gives a lower bound checked before the
                                       voxelisation (the parsed file itself is not counted) */
} sbr_import_options;

/* Voxelise a glTF 2.0 file (.glb, or .gltf with external or data-URI buffers and images): every
 * triangle of the default scene, node transforms applied, marks every voxel whose box it touches
 * (exact triangle-box overlap). The grid is the bounding cube of the mesh (side = the largest
 * extent, centred), 2^MaxDepth voxels along it (1..SBR_MAX_DEPTH); the scene's Origin and
 * VoxelSize carry that transform. Colour = base colour factor x COLOR_0 x base colour texture at
 * the interpolated coordinate (KHR_texture_transform applied), as linear RGB (sRGB textures are
 * decoded); normal = interpolated vertex normal, or the face normal. Where several triangles touch
 * a voxel their attributes are averaged, weighted by triangle area. With SBR_IMPORT_SOLID the inside is filled too (see the
 * flag). Options may be NULL (all defaults).
 * External files are read from the .gltf's folder only, unless AllowOutsideURIs; a warning in
 * OutStats (Warnings, WarningText) reports a result that is probably not what was meant.
 * Fails with SBR_ERROR_IO (missing or unreadable file, a URI outside the asset's folder),
 * SBR_ERROR_CORRUPT (malformed or truncated file, not a GLB, index
 * or accessor out of range, non-finite vertex, no triangles), SBR_ERROR_UNSUPPORTED (a required
 * extension such as Draco or meshopt compression, a GLB version other than 2, an undecodable
 * texture), SBR_ERROR_OUT_OF_MEMORY
 * (over a limit of the options) or SBR_ERROR_CANCELLED, with a message naming the file and cause. */
SBR_API sbr_result SBR_ImportGLBFile(const char* Path, uint32_t MaxDepth, const sbr_import_options* Options,
                                     sbr_svo** OutScene);

/* ---------------------------------------------------------------------------------------------
 * Scene files (docs/FORMAT.md): a whole scene in one checksummed little-endian binary file, and
 * MagicaVoxel .vox import and export
 *
 * Saving writes the tree compacted (the canonical block layout of a fresh build: no orphaned
 * slots, far pointers or records) to a temporary file in the destination's folder, syncs it and
 * renames it over the destination, so the previous file survives any failure. Loading checks the
 * header, every size against the file size, every section checksum and the whole structure
 * (SBR_ValidateScene) before it returns a scene; a file that fails any check is SBR_ERROR_CORRUPT
 * and creates nothing. The file records SVO_ENTRIES_PER_BLOCK: a library built with another
 * value refuses it (SBR_ERROR_UNSUPPORTED), as it refuses a newer format version.
 * Threads: saving and exporting read the scene (like SBR_GetSceneStats); loading and importing
 * create a new scene and may run concurrently from any number of threads.
 * ------------------------------------------------------------------------------------------- */
/* Version of the scene file format this library writes; it reads every version up to this one.
 * Version 2 holds the channel table and the user channels (docs/FORMAT.md); version 1, written on
 * request, holds colour and normal only. */
#define SBR_SCENE_FILE_VERSION 2

typedef struct sbr_save_options
{
    uint32_t NoSync; /* 1: skip fsync of the file and its folder (faster; not crash safe). 0: sync */
    /* Format version to write: 0 for SBR_SCENE_FILE_VERSION; 1 for readers from before version 2
     * (SBR_ERROR_UNSUPPORTED for a scene with user channels); anything else SBR_ERROR_INVALID_ARGUMENT. */
    uint32_t Version;
} sbr_save_options;

typedef struct sbr_load_options
{
    sbr_allocator Allocator; /* for the scene (zero: malloc/free) */
    /* Loading always proves the structure with per-block passes over the canonical layout (every
     * invariant of SBR_ValidateScene; docs/FORMAT.md), on Threads threads. 1: also run
     * SBR_ValidateScene (a tree walk, about twice the load time). */
    uint32_t FullValidation;
    /* Threads for the structure check (0: all hardware threads; small scenes use one). */
    uint32_t Threads;
    /* Byte budget of the loaded scene (0: the machine's available memory). The header gives the
     * exact size, so a file over the budget is refused (SBR_ERROR_OUT_OF_MEMORY) before any section
     * is read. */
    uint64_t MaxMemoryBytes;
} sbr_load_options;

/* Write Scene to Path (options may be NULL). SBR_ERROR_IO with the path and the system's reason
 * when the file cannot be written (the previous file, if any, is then unchanged), including a
 * folder that does not exist: folders are never created; SBR_ERROR_CORRUPT
 * when the scene itself fails SBR_ValidateScene; SBR_ERROR_UNSUPPORTED for Version 1 and a scene
 * with user channels, SBR_ERROR_INVALID_ARGUMENT for an unknown Version. */
SBR_API sbr_result SBR_SaveScene(const sbr_svo* Scene, const char* Path, const sbr_save_options* Options);
/* Read a scene file (options may be NULL). On failure *OutScene is NULL: SBR_ERROR_IO (missing,
 * unreadable, a directory), SBR_ERROR_CORRUPT (any check failed; the message names it),
 * SBR_ERROR_UNSUPPORTED (a newer format version, another SVO_ENTRIES_PER_BLOCK). */
SBR_API sbr_result SBR_LoadScene(const char* Path, const sbr_load_options* Options, sbr_svo** OutScene);

/* The same file image in memory. With Buffer == NULL only *OutSize (the exact file size) is set;
 * otherwise Capacity must be at least that (SBR_ERROR_INVALID_ARGUMENT, nothing written). */
SBR_API sbr_result SBR_SaveSceneToMemory(const sbr_svo* Scene, void* Buffer, size_t Capacity, size_t* OutSize);
/* The same with save options (may be NULL; NoSync is ignored). */
SBR_API sbr_result SBR_SaveSceneToMemoryWithOptions(const sbr_svo* Scene, const sbr_save_options* Options,
                                                    void* Buffer, size_t Capacity, size_t* OutSize);
SBR_API sbr_result SBR_LoadSceneFromMemory(const void* Data, size_t Size, const sbr_load_options* Options,
                                           sbr_svo** OutScene);

typedef struct sbr_scene_file_info
{
    uint32_t FormatVersion;
    uint32_t EntriesPerBlock; /* of the library that wrote it */
    uint32_t MaxDepth;
    int32_t ScaleExponent;
    sbr_dvec3 Origin;
    double VoxelSize;
    uint32_t HasColour, HasNormal;
    uint32_t Blocks;
    uint64_t Nodes, FarPtrs, AttrRecords;
    uint64_t FileBytes;
    uint32_t ChannelCount; /* channels, built-ins included (version 1: colour and normal as the flags say) */
} sbr_scene_file_info;
/* Read and check only the header of a scene file (magic, version, header checksum, sizes against
 * the file size); the sections are not read. */
SBR_API sbr_result SBR_ReadSceneFileInfo(const char* Path, sbr_scene_file_info* OutInfo);
/* The channel table of a scene file, checked, without reading the blocks (version 2: its channel
 * table section; version 1: the built-ins its flags name). *OutCount is the file's channel count;
 * the first min(Capacity, count) entries go to Out (Out may be NULL with Capacity 0), with Bytes
 * and UniformBlocks 0 (they need the blocks). */
SBR_API sbr_result SBR_ReadSceneFileChannels(const char* Path, sbr_channel_info* Out, uint32_t Capacity,
                                             uint32_t* OutCount);

typedef struct sbr_vox_options
{
    sbr_allocator Allocator; /* import: for the scene (zero: malloc/free) */
    uint32_t Threads;        /* import: construction threads (0: all hardware threads) */
    /* import: 1: re-derive normals from the occupancy around each voxel (minus the gradient of the
     * occupancy smoothed over a ball of radius 6), so that a flat sloped surface shades flat
     * instead of as a staircase of stripes; a voxel with as much around it on every side (inside,
     * alone, in a wall one voxel thick) gets +Y. 0: no normals (shaded by the face a ray enters). */
    uint32_t DeriveNormals;
    /* import: 1: also a "material" channel (u8, MODE; section "Channels") holding each voxel's
     * colour index, and the palette from the file's (entry k = colour index k, decoded from sRGB;
     * roughness 1, metalness 0; entry 0 keeps the default). Export needs no option: a scene with
     * a "material" channel always writes it (below). */
    uint32_t Material;
} sbr_vox_options;

/* Import a MagicaVoxel .vox file (versions 150 and 200): every model of the scene graph placed by
 * its transforms (translation and axis rotation; the first frame), or every model at the origin
 * without a scene graph; colours from the file's palette (or the default palette), decoded from
 * sRGB to linear. MagicaVoxel is z-up: its (x, y, z) becomes Sabre's (x, z, -y). The grid is the bounding box of the placed
 * models, 2^MaxDepth >= its largest side, with Origin its minimum corner. A file from
 * SBR_ExportVoxFile keeps the exported scene's Origin and VoxelSize in an SBRG chunk
 * (docs/FORMAT.md), and the scene gets them back; without that chunk VoxelSize is 1, so world
 * coordinates are MagicaVoxel's. A malformed SBRG chunk is SBR_ERROR_CORRUPT. The scene has
 * colours; .vox stores no normals (an exported scene's are not written), so with DeriveNormals they
 * are re-derived from the occupancy, and without it the scene has none and is shaded by the voxel
 * face a ray enters (a sloped surface shows the steps of its voxels). */
SBR_API sbr_result SBR_ImportVoxFile(const char* Path, const sbr_vox_options* Options, sbr_svo** OutScene);
/* Export the finest voxels of a scene of depth <= 11 (2048^3) as 256^3 models (one for depth
 * <= 8), each placed by a translation under one group, atomically as SBR_SaveScene. Colours are
 * mapped to a palette of at most 255 entries (exact when the scene has at most 255 distinct
 * colours; otherwise bucket means), encoded to sRGB (an 8-bit linear colour comes back from
 * import within 1 of each channel); a scene without colours exports white. A scene with a
 * "material" channel writes its values as the colour indices instead and its palette's albedos
 * (encoded to sRGB) as the file's palette, colour index k being palette entry k (material 0,
 * which MagicaVoxel does not show, stays 0 and imports as 0). The scene's Origin and
 * VoxelSize go into an SBRG chunk, which MagicaVoxel skips; normals are not written.
 * SBR_ERROR_UNSUPPORTED above depth 11. */
SBR_API sbr_result SBR_ExportVoxFile(const sbr_svo* Scene, const char* Path, const sbr_vox_options* Options);

/* ---------------------------------------------------------------------------------------------
 * GPU rendering (report chapter 6): an OpenGL 4.5 compute-shader ray caster
 *
 * A render data is a scene's copy in GPU storage buffers plus the compiled kernels, bound to one
 * OpenGL context: the caller's current context (a window from GLFW, SDL, ...), or a headless EGL
 * context that the library creates (no window system, no DISPLAY: Mesa llvmpipe in CI, NVIDIA's
 * EGL on a server). With the caller's context every call must be made with that context current;
 * a headless one is made current by the calls themselves (and the EGL binding before is restored).
 * The kernel runs the CPU ray caster's traversal (src/trace/traverse.h) and shading, so the images
 * agree. Calls on one render data are not thread safe. A build without OpenGL (CMake
 * SABRE_WITH_GL=OFF) has these functions, failing with SBR_ERROR_UNSUPPORTED.
 * Failures name their cause: no current context, OpenGL below 4.5 or without compute shaders, a
 * kernel that does not compile or link (with the driver's log), a scene over the GPU's buffer
 * limits (SBR_ERROR_UNSUPPORTED); buffers the GPU cannot allocate (SBR_ERROR_OUT_OF_MEMORY); a GL
 * error raised by a call (SBR_ERROR_INTERNAL, with the KHR_debug message when Debug is set).
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_render_data sbr_render_data;

typedef enum sbr_gl_context
{
    SBR_GL_CONTEXT_CURRENT = 0, /* the context current on the calling thread */
    SBR_GL_CONTEXT_HEADLESS = 1 /* a headless EGL context owned by the render data */
} sbr_gl_context;

typedef enum sbr_gpu_precision
{
    SBR_GPU_PRECISION_AUTO = 0,  /* float up to MaxDepth 14, double for deeper scenes */
    SBR_GPU_PRECISION_FLOAT = 1, /* fastest; rays through voxel edges may go the other way */
    SBR_GPU_PRECISION_DOUBLE = 2 /* GLSL double: the CPU ray caster's arithmetic */
} sbr_gpu_precision;

typedef struct sbr_render_data_options
{
    sbr_gl_context Context;      /* 0: the current context */
    sbr_gpu_precision Precision; /* 0: auto */
    /* 1: KHR_debug output (and a debug context when headless); any GL error message fails the call.
     * Installs the library's debug callback on the context. 0: glGetError checks only. */
    uint32_t Debug;
    uint32_t EglPlatform;        /* headless: 0 surfaceless then device, 1 surfaceless only, 2 device only */
    /* Largest storage buffer to use (0: GL_MAX_SHADER_STORAGE_BLOCK_SIZE). Node and attribute data
     * are split over up to 8 buffers each of at most this size. */
    uint64_t MaxBufferBytes;
    /* 1: no beam pre-pass (each ray traced from the eye; for comparisons). 0: a first pass bounds
     * the first hit of each 8x8 tile's rays, which then start just before it (same hits). */
    uint32_t NoBeam;
    /* Bytes of the staging ring through which uploads go (0: 16 MiB): a persistently mapped buffer
     * in 4 slots, each fenced after its copies; the CPU writes a slot again only once the GPU has
     * copied out of it (waiting if need be: sbr_gpu_update_stats.FenceWaits). */
    uint64_t StagingBytes;
} sbr_render_data_options;

/* Upload a scene. Options may be NULL (defaults). The render data keeps no pointer to the scene. */
SBR_API sbr_result SBR_CreateRenderData(const sbr_svo* Scene, const sbr_render_data_options* Options,
                                        sbr_render_data** OutRenderData);
/* Free the GPU objects (and a headless context). NULL is ignored. */
SBR_API void SBR_DestroyRenderData(sbr_render_data* RenderData);
/* GPU user shading (SBR_SHADING_USER in SBR_DrawRenderData): Source is GLSL 4.50 defining
 *   vec3 sbr_user_shade(SbrHit H);   the linear RGB of a hit, encoded to sRGB as built-in shading
 * with struct SbrHit { vec3 Position; float Distance; vec3 Dir; ivec3 FaceNormal; vec3 Normal;
 * vec3 Light; uint Depth; uint Blk, Rec; } (the inputs of sbr_shade_input; Blk = 0xFFFFFFFF at the
 * root cell) and the helpers uint sbr_channel_uint(SbrHit, uint Channel, uint Component),
 * float sbr_channel_float(...), uvec4 sbr_channel_raw(SbrHit, uint Channel),
 * SbrPaletteEntry sbr_palette(uint Index) {Albedo, Roughness, Metalness, Emission, User}, and
 * SBR_CHANNEL_<name> (each channel's index). It is compiled at once; a source that does not
 * compile is refused (SBR_ERROR_INVALID_ARGUMENT, the message naming its line: "user shader line
 * N: ...") and the previous shader stays. NULL removes the shader. */
SBR_API sbr_result SBR_SetRenderShader(sbr_render_data* RenderData, const char* Source);

typedef struct sbr_gpu_update_stats
{
    uint64_t BlocksUploaded;
    uint64_t BytesUploaded;  /* bytes sent to the GPU by this call */
    uint32_t BuffersGrown;   /* buffers reallocated at twice their capacity (copied on the GPU) */
    uint32_t Recompiled;     /* 1 when the kernel was rebuilt (a buffer was added) */
    double WallMs;           /* host time of the call (with SBR_GPU_UPDATE_WAIT: until the GPU copy is done) */
    uint32_t FenceWaits;     /* times the call waited for the GPU to release a staging slot */
    uint32_t BlocksMoved;    /* SBR_UpdateRenderDataRanges: blocks whose records or far pointer table outgrew its
                                place and moved (that table sent whole; the nodes still by range) */
} sbr_gpu_update_stats;

/* Bring the GPU copy up to date with Scene after edits: re-upload the listed blocks (block indices,
 * e.g. sbr_block_change.Block from the edits' change tracking; blocks the scene gained since the
 * last upload must be listed too), or with Blocks == NULL every block. A block whose attribute
 * records or far pointers outgrew their space moves to the end of its buffer; buffers grow by
 * doubling, copied on the GPU. The root and scene-wide attributes are always refreshed.
 * Scene must be the scene the render data was created from (same depth and attributes).
 * OutStats is optional. */
SBR_API sbr_result SBR_UpdateRenderData(sbr_render_data* RenderData, const sbr_svo* Scene, const uint32_t* Blocks,
                                        size_t BlockCount, sbr_gpu_update_stats* OutStats);

/* SBR_UpdateRenderDataRanges flags. */
#define SBR_GPU_UPDATE_WAIT 1u /* return only once the GPU copy is complete (for timing) */

/* As SBR_UpdateRenderData, sending only the byte ranges that changed, from the edits' change
 * tracking (SBR_TakeChanges): per listed block its node words and first-record offsets
 * [NodeBegin, NodeEnd), far pointers [FarPtrBegin, FarPtrEnd) and record bytes [AttrBegin,
 * AttrEnd) (widened to whole 4-byte words), every entry of a block listed several times; where
 * a block's records or far pointer table outgrew its GPU space, that table alone moves to a new
 * place and is sent whole, and blocks the scene gained are sent whole (list them).
 * After a compaction (sbr_change_info.Relaid) use SBR_UpdateRenderData with Blocks == NULL.
 * In a scene with user channels (sbr_change_info.UserRanges) each listed block's user streams are
 * sent whole, once per update: SBR_UpdateRenderDataBlockRanges (below) sends their ranges.
 * Flags: 0 or SBR_GPU_UPDATE_WAIT. */
SBR_API sbr_result SBR_UpdateRenderDataRanges(sbr_render_data* RenderData, const sbr_svo* Scene,
                                              const sbr_block_change* Changes, size_t Count, uint32_t Flags,
                                              sbr_gpu_update_stats* OutStats);

/* ---------------------------------------------------------------------------------------------
 * Block ranges: change tracking for any channel set (docs/design/attributes.md, 2.11)
 *
 * SBR_TakeBlockRanges is SBR_TakeChanges for scenes with any channels: the same blocks, entries
 * and node and far pointer ranges, with record ranges as record indices, which every stream of
 * the block shares (the built-ins' stream 0 and one stream per user channel), so one range covers
 * every channel. An edit that rewrites a record rewrites it in every stream (a group of nodes laid
 * out again moves all its records), so ChannelMask names every channel whose stream the block
 * stores a value per record (a uniform stream holds one value, which an edit never changes: a
 * different value first makes it a value per record).
 * It takes (clears) the list as SBR_TakeChanges does, the palette flag included; the two calls
 * share one list, so a caller uses one of them. With Out == NULL only *OutInfo is filled; else
 * Out must hold the OutInfo->ChangedBlocks entries (SBR_ERROR_INVALID_ARGUMENT otherwise,
 * nothing taken). OutInfo->Bytes counts the listed node, far pointer and record bytes, the
 * records at the bytes of every listed stream.
 * SBR_UpdateRenderDataBlockRanges uploads exactly those ranges: per entry the node words and their
 * groups' directory words, the far pointers and, of each channel's stream in ChannelMask, the range's records
 * (widened to whole 4-byte words). A stream that outgrew its place on the GPU, or that became a
 * value per record from one value (uniform, sbr_channel_info.UniformBlocks), moves and is sent
 * whole, with the block's directory entry; blocks the scene gained are sent whole. After a
 * compaction (Relaid) use SBR_UpdateRenderData with Blocks == NULL. Flags: 0 or
 * SBR_GPU_UPDATE_WAIT.
 * ------------------------------------------------------------------------------------------- */
#define SBR_RANGE_STREAMS_CHANGED 1u /* sbr_block_range.Flags: a uniform stream of the block became a
                                        value per record since the last take (on the block's first
                                        entry; may also follow an edit that was rolled back) */
typedef struct sbr_block_range
{
    uint32_t Block;
    uint32_t NodeBegin, NodeEnd;     /* node slots [Begin, End) (their groups' directory words with them) */
    uint32_t FarPtrBegin, FarPtrEnd; /* far pointer table entries */
    uint32_t RecordBegin, RecordEnd; /* record indices [Begin, End), shared by every stream */
    uint32_t ChannelMask;            /* bit c: channel c's values in the range changed (colour and normal
                                        share one stream: both or neither); 0 when the range is empty */
    uint32_t Flags;                  /* SBR_RANGE_STREAMS_CHANGED */
} sbr_block_range;
SBR_API sbr_result SBR_TakeBlockRanges(sbr_svo* Scene, sbr_block_range* Out, size_t Capacity, sbr_change_info* OutInfo);
SBR_API sbr_result SBR_UpdateRenderDataBlockRanges(sbr_render_data* RenderData, const sbr_svo* Scene,
                                                   const sbr_block_range* Ranges, size_t Count, uint32_t Flags,
                                                   sbr_gpu_update_stats* OutStats);

/* Where a frame goes. Any combination; all zero renders into the render data's own image only (in
 * depth shading the grey levels are then not made: only the distances, as a depth-only renderer). */
typedef struct sbr_gpu_target
{
    uint8_t* RGBA;       /* optional: 4 * W * H bytes read back, row 0 at the top (as the CPU renderer) */
    float* Depth;        /* optional: W * H world distances, +infinity on a miss */
    int32_t* Cells;      /* optional: 4 * W * H: the hit cell's min corner (voxels) and log2 of its
                            side, per pixel, or four -1 on a miss (picking, tests) */
    const char* PNGPath; /* optional: the image written as a PNG file */
    /* 1: draw the image into the current draw framebuffer with a fullscreen triangle, over the
     * current viewport (uses program, vertex array and texture unit 0 bindings; restores none). */
    uint32_t Present;
} sbr_gpu_target;

typedef struct sbr_gpu_frame_stats
{
    double GpuMs;          /* GPU time of the frame's dispatches, by GpuTimer */
    const char* GpuTimer;  /* "GL_TIME_ELAPSED", or "GL_TIMESTAMP pair" where GL_TIME_ELAPSED does not
                              cover compute work (llvmpipe reports about 1 ns); a static string */
    double ElapsedMs;      /* the GL_TIME_ELAPSED query */
    double TimestampMs;    /* the GL_TIMESTAMP pair around the dispatches */
    double WallMs;         /* host time of the whole call, read back included */
    uint64_t Rays;         /* primary rays (W * H) */
    uint32_t ReadBack;     /* 1 when the image was read back: then Hits and the depths are set */
    uint64_t Hits;
    double DepthMin, DepthMax, DepthMean; /* over hits, world units */
    double BeamMs;         /* of the frame: the beam pre-pass (GL_TIMESTAMP pair; 0 when it did not run) */
    double RaycastMs;      /* of the frame: the ray-casting pass (GL_TIMESTAMP pair) */
} sbr_gpu_frame_stats;

/* Ray cast one frame with the camera of View (as SBR_RenderImageCPU: the same rays, shading modes,
 * level of detail, light, sky and shadow options; Options->Threads is ignored). Options may be
 * NULL. Target and OutStats are optional. Waits for the GPU (the timer queries). */
SBR_API sbr_result SBR_DrawRenderData(sbr_render_data* RenderData, const sbr_view_data* View,
                                      const sbr_render_options* Options, const sbr_gpu_target* Target,
                                      sbr_gpu_frame_stats* OutStats);

typedef struct sbr_render_data_info
{
    char Renderer[128];          /* GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)" */
    char Version[128];           /* GL_VERSION */
    char Platform[64];           /* "current context", or the EGL platform of a headless context */
    uint64_t MaxStorageBlockBytes; /* GL_MAX_SHADER_STORAGE_BLOCK_SIZE */
    uint64_t BufferLimitBytes;   /* the limit used per buffer */
    uint32_t BlockBuffers;       /* buffers holding nodes (and per-node attribute offsets) */
    uint32_t RecordBuffers;      /* buffers holding attribute records */
    uint32_t Double;             /* 1: the kernel traverses in double */
    uint64_t GpuBytes;           /* bytes of all GPU buffers (capacity) */
    uint64_t AttributeBytes;     /* GPU bytes used by attributes: records plus the rank directory (4 bytes per 8 nodes) */
    uint64_t RawAttributeBytes;  /* the records' own bytes (8 a record with colour and normal) */
    uint64_t GLErrors;           /* GL errors seen since creation (zero unless a call failed) */
} sbr_render_data_info;
SBR_API sbr_result SBR_GetRenderDataInfo(const sbr_render_data* RenderData, sbr_render_data_info* OutInfo);

/* One-shot: render a scene on the GPU into memory (as SBR_RenderImageCPU, same arguments), through
 * the current context if there is one, else a temporary headless context. OutDepth and OutStats
 * are optional. */
SBR_API sbr_result SBR_RenderImageGPU(const sbr_svo* Scene, const sbr_view_data* View,
                                      const sbr_render_options* Options, uint8_t* OutRGBA, float* OutDepth,
                                      sbr_gpu_frame_stats* OutStats);

/* ---------------------------------------------------------------------------------------------
 * Built-in samplers for demos and tests. The parameter struct is the sampler's UserData and
 * must outlive the SBR_CreateScene call. All lengths are in voxels of the scene being built.
 * Given NULL parameters they return an empty sampler (SamplerFn NULL), which SBR_CreateScene
 * refuses with SBR_ERROR_NULL_POINTER (a data sampler: the attribute is left out).
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_sphere_params
{
    sbr_dvec3 Centre; /* voxels, e.g. (N/2, N/2, N/2) */
    double Radius;    /* voxels */
    double Thickness; /* shell only: 0 = the voxels the surface passes through */
    sbrv3 Colour;     /* colour sampler: zero = colour by position */
} sbr_sphere_params;

/* Solid sphere: a voxel is occupied when its centre lies within Radius of Centre. */
SBR_API sbr_shape_sampler SBR_SolidSphereSampler(const sbr_sphere_params* Params);
/* Sphere shell: a voxel is occupied when its box holds points both inside and outside. */
SBR_API sbr_shape_sampler SBR_SphereShellSampler(const sbr_sphere_params* Params);
/* Radial unit normal, and colour (Params->Colour, linear, or zero: (box centre - Centre) /
 * (2 Radius) + 0.5 as the sRGB colour shown, i.e. the position in the sphere's bounding cube,
 * stored as SBR_ColourFromSRGB of it). */
SBR_API sbr_data_sampler SBR_SphereNormalSampler(const sbr_sphere_params* Params);
SBR_API sbr_data_sampler SBR_SphereColourSampler(const sbr_sphere_params* Params);

typedef struct sbr_box_params
{
    sbr_ivec3 Min, Max; /* voxels [Min, Max) */
    sbrv3 Colour;       /* zero: white */
} sbr_box_params;
SBR_API sbr_shape_sampler SBR_BoxSampler(const sbr_box_params* Params);
SBR_API sbr_data_sampler SBR_BoxColourSampler(const sbr_box_params* Params);
/* Outward normal of the nearest face. */
SBR_API sbr_data_sampler SBR_BoxNormalSampler(const sbr_box_params* Params);

typedef struct sbr_terrain_params
{
    uint32_t Seed;
    double BaseHeight; /* voxels (0: a quarter of the scene) */
    double Amplitude;  /* voxels (0: a quarter of the scene) */
    double Wavelength; /* voxels of the first octave (0: half the scene) */
    uint32_t Octaves;  /* 0: 6 */
    uint32_t SceneSize;/* voxels along an axis (2^MaxDepth); required */
} sbr_terrain_params;
/* Fractal value-noise height field, flat water below BaseHeight - 0.4 Amplitude: voxel (x, y, z)
 * is occupied when y + 0.5 < h(x + 0.5, z + 0.5). */
SBR_API sbr_shape_sampler SBR_TerrainSampler(const sbr_terrain_params* Params);
/* Colours by height (water, sand, grass, rock, snow; a palette of sRGB colours, stored linear)
 * and the height field's normal. */
SBR_API sbr_data_sampler SBR_TerrainColourSampler(const sbr_terrain_params* Params);
SBR_API sbr_data_sampler SBR_TerrainNormalSampler(const sbr_terrain_params* Params);
/* The height h at a column (voxels), for tests and tools. */
SBR_API double SBR_TerrainHeight(const sbr_terrain_params* Params, double X, double Z);

/* Pack helpers for attribute values. */
SBR_API uint32_t SBR_PackColour(sbrv3 Colour);   /* RGB 0..1 to RGBA8, alpha 255 */
/* The sRGB transfer function (IEC 61966-2-1) per channel, clamped to 0..1: a colour as people
 * and files speak it (hex codes, colour pickers, .vox palettes, PNG) to the linear colour the
 * library stores, and back. */
SBR_API sbrv3 SBR_ColourFromSRGB(sbrv3 SRGB);
SBR_API sbrv3 SBR_ColourToSRGB(sbrv3 Linear);
SBR_API sbrv3 SBR_UnpackColour(uint32_t Colour);
SBR_API uint32_t SBR_PackNormal(sbrv3 Normal);   /* octahedral, 16 + 16 bits */
SBR_API sbrv3 SBR_UnpackNormal(uint32_t Packed);

/* ---------------------------------------------------------------------------------------------
 * Worlds: an unbounded world of tiles, generated on demand, streamed within a memory budget
 *
 * A world is a grid of cubic tiles of 2^TileLog2 voxels per side, addressed by 64-bit voxel
 * coordinates (x and z unbounded; y over TileLayers layers from MinTileY). Each resident tile is
 * an sbr_svo of its own, built by the sampler build from the world's generator shifted to the
 * tile, at full resolution (level 0) or at a coarser level k (voxels of 2^k, depth TileLog2 - k).
 * A coarse level is always the level-of-detail reduction of the full-resolution tile (its tree cut
 * at that depth, with the full tile's interior attributes), so levels never disagree at tile
 * borders and distant views show edits. Everything is computed tile-relative and camera-relative,
 * so a world 2^40 voxels out behaves exactly like one at the origin.
 *
 * Positions (camera, ray origins, brush anchors) are a 64-bit voxel plus a fractional offset
 * (a double at 2^40 resolves only 2^-12). World units are voxels times VoxelSize.
 *
 * Residency: SBR_UpdateWorld, called once a frame, never waits for generation. It queues the
 * tiles the camera needs (nearest and in view first), takes what the workers finished, evicts
 * tiles beyond the view distance and, near the budget, the least useful ones; a tile's coarser
 * version stays until its finer one is ready, and every tile within the view distance is
 * resident at least at the coarsest level the policy keeps (no holes). The memory budget is hard:
 * every byte the world's tiles and workers hold goes through one counting allocator that refuses
 * allocations past it (a worker whose tile does not fit retries it later).
 *
 * Thread safety
 * - The world's calls are made from one thread at a time (the "main" thread; any thread may be
 *   it, one at a time), except SBR_GetWorldStats, which any thread may call at any time.
 * - The generator's samplers are called from the world's worker threads, several at once, and
 *   from the calling thread (creation, camera jumps, settling, edits on missing tiles): they must
 *   be safe to call concurrently and must not modify shared state unsynchronised.
 * - The error callback is called only from the thread calling SBR_UpdateWorld, SBR_SettleWorld,
 *   SBR_SaveWorld, SBR_CreateWorld or SBR_DestroyWorld, one call at a time.
 * - Scenes handed out by SBR_GetWorldTiles are read-only and valid until the next world call
 *   other than SBR_GetWorldStats, SBR_GetWorldTiles, SBR_WorldCastRay, the slot calls and
 *   SBR_RenderWorldCPU (the readers, which never change the resident set).
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_lvec3 { int64_t X, Y, Z; } sbr_lvec3; /* 64-bit voxel (or tile) coordinates */

/* A position: the corner of voxel Voxel plus Offset voxels (any finite offset is accepted and
 * folded into Voxel, so that the stored offset lies in [0, 1)). */
typedef struct sbr_world_pos
{
    sbr_lvec3 Voxel;
    sbr_dvec3 Offset;
} sbr_world_pos;

/* A cube of world voxels: [Min, Min + Size) on each axis, Size a power of two. */
typedef struct sbr_world_box
{
    sbr_lvec3 Min;
    int64_t Size;
} sbr_world_box;

/* Generator samplers over world boxes (as the scene samplers, sbr_shape_fn and friends, in 64-bit
 * world voxel coordinates). Called from several threads at once (see Thread safety above). */
typedef sbr_shape_class (*sbr_world_shape_fn)(sbr_world_box Box, const void* UserData);
typedef void (*sbr_world_shape8_fn)(sbr_world_box Parent, const void* UserData, uint8_t* OutOccupied,
                                    uint8_t* OutFull);
typedef sbrv3 (*sbr_world_data_fn)(sbr_world_box Box, const void* UserData);
/* A user channel's value on a leaf box (as sbr_value_fn; OutValue is zeroed before the call). */
typedef void (*sbr_world_value_fn)(sbr_world_box Box, const void* UserData, sbr_value* OutValue);

typedef struct sbr_world_generator
{
    sbr_world_shape_fn Shape;      /* required */
    sbr_world_shape8_fn Children;  /* optional: the 8 children at once (as sbr_shape8_fn) */
    sbr_world_data_fn Colour;      /* optional: NULL, tiles store no colours */
    sbr_world_data_fn Normal;      /* optional: NULL, tiles store no normals */
    const void* UserData;          /* passed to every sampler; must outlive the world */
    /* Optional per-tile preparation (both or neither): BeginTile is called once before a tile is
     * sampled, on the thread that builds it, with the tile's box; what it returns (non-NULL) is
     * passed to that tile's samplers as their UserData instead of UserData (e.g. the tile's height
     * map), and EndTile frees it after the build. Scratch memory should come from Allocator (the
     * world's budget); NULL from BeginTile means out of memory (the tile is retried later). */
    void* (*BeginTile)(sbr_world_box Tile, const void* UserData, const sbr_allocator* Allocator);
    void (*EndTile)(void* TileData, const void* UserData, const sbr_allocator* Allocator);
    /* Names written to (and checked against) a store's manifest: the generator and its parameters
     * as canonical text. NULL: "" (a store then only matches worlds that also give ""). */
    const char* Name;
    const char* Parameters;
    /* User channels' samplers (section "World channels"): NULL, or one per channel of
     * sbr_world_desc.Channels, in its order (a NULL entry gives that channel its default); called
     * on every leaf box of a full-resolution tile, with the UserData the other samplers get. */
    const sbr_world_value_fn* Values;
} sbr_world_generator;

/* Level-of-detail policy. Level k keeps voxels of 2^k (tile depth TileLog2 - k). By distance, a
 * tile is at the finest level k whose reach covers its nearest point to the eye: level 0 within
 * FullDetailDistance, level k within FullDetailDistance x 2^k. A tile in the camera's view is
 * wanted ViewLevels levels finer than that (at least level 0), one out of view ViewLevels coarser
 * (at most CoarsestLevel); beyond the view distance, at CoarsestLevel. Refinements go breadth
 * first, one level a job, the tiles in view whose voxels look largest on screen first, while the
 * world holds less than 80% of its budget: the budget, not the policy, bounds the detail a view
 * gets. */
typedef struct sbr_world_lod
{
    /* Voxels (0: the distance at which one voxel covers LodPixels / 2 pixels of the camera given
     * to SBR_CreateWorld, so that a tile's voxels cover at most LodPixels pixels at its nearest
     * point and ground within view shows detail down to the renderer's cut). */
    double FullDetailDistance;
    double LodPixels;  /* for the default FullDetailDistance (0: 1 pixel) */
    /* The coarsest level kept (0: the level the view distance needs, at most TileLog2). Every tile
     * within the view distance is resident at least at this level. */
    uint32_t CoarsestLevel;
    /* Levels finer in view and coarser out of view (0: 2; SBR_WORLD_VIEW_LEVELS_NONE: the
     * distance alone decides, in view or not). At most 16. */
    uint32_t ViewLevels;
} sbr_world_lod;
#define SBR_WORLD_VIEW_LEVELS_NONE 0xFFFFFFFFu

/* Called with a failure the world could not report through a return value (a worker's build
 * failed for a reason other than memory, a store write failed, a stored tile was corrupt).
 * Tile is the tile concerned. See Thread safety for where it is called from. */
typedef void (*sbr_world_error_fn)(sbr_result Result, const char* Message, sbr_lvec3 Tile, void* UserData);

/* A camera: the eye as a world position, and a view (sbr_view_data, camera-relative: its Position
 * is ignored and taken as the eye; Forward, Right, Up, FovY, Width and Height are used). */
typedef struct sbr_world_camera
{
    sbr_world_pos Eye;
    sbr_view_data View;
} sbr_world_camera;

typedef struct sbr_world_desc
{
    uint32_t TileLog2;   /* tile side 2^TileLog2 voxels, 4..SBR_MAX_DEPTH (0: 9, 512 voxels) */
    double VoxelSize;    /* world units per voxel (0: 1) */
    int64_t MinTileY;    /* the lowest tile layer (tile y index; 0: tiles start at y = 0) */
    uint32_t TileLayers; /* tile layers along y from MinTileY (0: 1) */
    sbr_world_generator Generator; /* required */
    uint32_t Workers;    /* generation worker threads (0: hardware threads - 1, at least 1) */
    uint64_t BudgetBytes;/* hard limit on all the world holds (0: 512 MiB) */
    double ViewDistance; /* voxels, horizontal and vertical (0: 4096) */
    sbr_world_lod Lod;
    /* The camera the world starts at: creation builds the coarsest ring around it. */
    sbr_world_camera Camera;
    /* Main-thread work per SBR_UpdateWorld (installing finished tiles, evicting), in thread CPU
     * milliseconds (0: 1.5). Work past it waits for the next update. */
    double UpdateBudgetMs;
    /* Optional store folder (NULL: none). Tiles found there are loaded instead of generated;
     * edited tiles are written when evicted, on SBR_SaveWorld and on SBR_DestroyWorld. A store
     * whose manifest (generator name and parameters, tile size, voxel size, channels, format
     * version) differs from the world's is refused. */
    const char* StoreFolder;
    uint32_t CreateStore; /* 1: create the folder and manifest when absent */
    sbr_world_error_fn ErrorFn; /* optional */
    void* ErrorUserData;
    /* Allocation hooks for everything the world holds (zero: malloc/free); the budget is
     * enforced on top of them. A failed allocation in a worker makes it retry that tile later. */
    sbr_allocator Allocator;
    /* User channels of every tile (as sbr_scene_desc.Channels: after the built-in colour and normal
     * the generator has, in the tiles' table; section "World channels"); their values come from
     * Generator.Values. Named in the store's manifest. */
    const sbr_channel_desc* Channels;
    uint32_t ChannelCount;
} sbr_world_desc;

/* Opaque world handle. */
typedef struct sbr_world sbr_world;

/* Create a world and build, on the calling thread and the workers, the coarsest level of every
 * tile within the view distance of Desc->Camera (and a prefetch margin of max(one tile, an eighth
 * of the view distance) past it) before returning. That takes the generation time
 * of those tiles at full resolution (coarse levels are cut from it), in proportion to the area of
 * the view disc, pi ViewDistance^2 columns, spread over the workers and the calling thread. It then
 * settles Desc->Camera (as SBR_SettleWorld, on the calling thread), so that the first frame shows
 * the detail the policy and the budget give that view. Fails with SBR_ERROR_OUT_OF_MEMORY, naming the bytes needed
 * and the budget, when even that ring does not fit the budget; SBR_ERROR_INVALID_ARGUMENT for a
 * bad field (named); the store's errors when its manifest does not match. */
SBR_API sbr_result SBR_CreateWorld(const sbr_world_desc* Desc, sbr_world** OutWorld);
/* Write the edited tiles and a changed palette to the store (when there is one), stop the
 * workers and free everything.
 * A write that fails is reported through the error callback (the data is then lost: call
 * SBR_SaveWorld first to handle it). NULL is ignored. */
SBR_API void SBR_DestroyWorld(sbr_world* World);

/* One frame's residency work for Camera (see "Residency" above); never waits for generation.
 * A camera that jumped farther than the view distance since the last update first builds the
 * coarsest ring around the new eye, as SBR_CreateWorld does (and takes as long). */
SBR_API sbr_result SBR_UpdateWorld(sbr_world* World, const sbr_world_camera* Camera);
/* As SBR_UpdateWorld, then waits until every tile the camera asks for is resident at the level
 * the policy wants (for tests, screenshots and benchmarks). Takes the generation time of those
 * tiles. */
SBR_API sbr_result SBR_SettleWorld(sbr_world* World, const sbr_world_camera* Camera);
/* Write every edited tile, and the palette where it changed, to the store now
 * (SBR_ERROR_UNSUPPORTED without a store). A tile whose write fails stays resident and dirty; the
 * first failure is returned. */
SBR_API sbr_result SBR_SaveWorld(sbr_world* World);

typedef struct sbr_world_stats
{
    uint64_t ResidentBytes;      /* everything the world holds now (tiles, workers' builds) */
    uint64_t ResidentBytesMax;   /* the most it held since creation */
    uint64_t BudgetBytes;
    uint64_t TilesResident;      /* tiles with at least one level resident */
    uint64_t TilesPerLevel[21];  /* resident tiles by their finest resident level */
    uint64_t TilesQueued;        /* tiles waiting for a worker */
    uint64_t TilesBuilding;      /* tiles a worker is building */
    uint64_t TilesGenerated;     /* tiles built from the generator since creation (each at the level
                                    wanted: a coarse level directly, without its full tile) */
    uint64_t TilesLoaded;        /* tiles read from the store */
    uint64_t VoxelsGenerated;    /* full-resolution voxels the generated tiles were built from */
    uint64_t TilesEvicted;       /* tile levels dropped since creation */
    uint64_t DirtyTiles;         /* edited tiles not yet written */
    uint64_t StoreBytes;         /* bytes of tile files in the store */
    uint64_t StoreErrors;        /* failed store writes and reads since creation */
    uint64_t CorruptTiles;       /* stored tiles found corrupt (set aside, shown from the generator) */
    uint64_t BuildRetries;       /* tile builds that failed for memory and were retried */
    uint64_t Updates;            /* SBR_UpdateWorld calls */
    double LastUpdateMs;         /* thread CPU time of the last SBR_UpdateWorld */
    double GenerateMsTotal;      /* worker time spent generating tiles */
    uint32_t TileLog2;
    uint32_t CoarsestLevel;      /* the level the policy keeps everywhere within the view distance */
    double FullDetailDistance;   /* voxels, as resolved from the policy */
} sbr_world_stats;
SBR_API sbr_result SBR_GetWorldStats(const sbr_world* World, sbr_world_stats* OutStats);

/* Rays through the world: tile-grid traversal, then each resident tile's octree at its finest
 * resident level. */
typedef struct sbr_world_ray
{
    sbr_world_pos Origin;
    sbr_dvec3 Dir;      /* need not be normalised, must not be zero */
    double MaxDistance; /* world units (0: the view distance) */
    double LodFactor;   /* as sbr_ray (0: off) */
} sbr_world_ray;

typedef struct sbr_world_hit
{
    uint32_t Hit;         /* 1 when the ray entered an occupied cell */
    uint32_t Level;       /* resident level of the tile hit (0: full resolution) */
    double Distance;      /* world units from the origin to the entry point */
    sbr_lvec3 Tile;       /* the tile hit */
    sbr_lvec3 CellMin;    /* the cell hit, world voxels */
    int64_t CellSize;
    sbr_lvec3 Voxel;      /* the finest voxel at the entry point */
    sbr_ivec3 FaceNormal; /* the face entered (zero if the origin was inside) */
    uint32_t Colour;      /* RGBA8 of the cell (0 without colours) */
    sbrv3 Normal;         /* the stored normal (zero without normals) */
} sbr_world_hit;
SBR_API sbr_result SBR_WorldCastRay(const sbr_world* World, const sbr_world_ray* Ray, sbr_world_hit* OutHit);
/* The world forms of SBR_GetNearestLeafSlot and SBR_GetNearestFreeSlot (place and destroy), up to
 * the view distance, at the resident levels (full resolution where the eye is near). */
SBR_API sbr_result SBR_WorldNearestLeafSlot(const sbr_world* World, sbr_world_pos Origin, sbr_dvec3 Dir,
                                            uint32_t* OutFound, sbr_lvec3* OutVoxel);
SBR_API sbr_result SBR_WorldNearestFreeSlot(const sbr_world* World, sbr_world_pos Origin, sbr_dvec3 Dir,
                                            uint32_t* OutFound, sbr_lvec3* OutVoxel);

/* Edits across tiles. Each call is all or nothing across every tile it touches: on any failure
 * every tile is exactly as before. A touched tile that is not resident at full resolution (or is
 * still being built) is first brought to full resolution on the calling thread (loaded from the
 * store or generated): the call then takes up to the generation time of the touched tiles. An
 * edited tile is dirty: it stays resident (counted in the budget) until it is written to the
 * store; without a store it is never evicted. Its coarse levels are re-derived from it.
 * Deletes and remove brushes re-derive the normals of the voxels they expose (as SBR_DeleteVoxel
 * does), across tile borders as one scene holding the region would (for a brush, where its part
 * within two voxels of a border holds at most 2^20 voxels per border; past that, each tile's from
 * its own voxels). Voxels outside the world's tile layers are SBR_ERROR_OUT_OF_RANGE. */
SBR_API sbr_result SBR_WorldInsertVoxel(sbr_world* World, sbr_lvec3 Voxel, const sbr_voxel_attr* Attr);
SBR_API sbr_result SBR_WorldDeleteVoxel(sbr_world* World, sbr_lvec3 Voxel);

/* A brush (sbr_brush) whose Centre is in voxels relative to the corner of voxel Anchor (World = 1:
 * Centre, Radius and HalfExtent in world units, still relative to Anchor). */
typedef struct sbr_world_brush
{
    sbr_lvec3 Anchor;
    sbr_brush Brush;
} sbr_world_brush;
SBR_API sbr_result SBR_WorldApplyBrush(sbr_world* World, const sbr_world_brush* Brush, uint64_t* OutVoxelsChanged);

/* The batch calls of "Batch edits" over world voxels (the same values, options and results). */
SBR_API sbr_result SBR_WorldInsertVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                         const sbr_voxel_values* Values, const sbr_batch_options* Options,
                                         sbr_batch_result* OutResult);
SBR_API sbr_result SBR_WorldDeleteVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                         const sbr_batch_options* Options, sbr_batch_result* OutResult);
SBR_API sbr_result SBR_WorldPaintVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                        const sbr_voxel_values* Values, const sbr_batch_options* Options,
                                        sbr_batch_result* OutResult);
/* Full-resolution queries (tiles not resident at full resolution are brought there, as for edits).
 * OutInfo->Leaf is in the voxels of the tile holding Voxel, relative to the tile's corner. */
SBR_API sbr_result SBR_WorldQueryVoxel(sbr_world* World, sbr_lvec3 Voxel, sbr_voxel_info* OutInfo);
SBR_API sbr_result SBR_WorldQueryVoxels(sbr_world* World, const sbr_lvec3* Voxels, size_t Count,
                                        const sbr_voxel_query_arrays* Out, const sbr_batch_options* Options,
                                        sbr_batch_result* OutResult);

/* Render the resident world on the CPU (as SBR_RenderImageCPU: the same pixel rays, shading modes,
 * level of detail and options), traversing the tile grid, then each tile's octree, in
 * camera-relative coordinates, up to the view distance. With Shadows, each hit's shadow ray is
 * traced through the tiles too (at their resident levels, up to the view distance). Depths are
 * world distances from the eye. OutDepth and OutStats are optional. With LodPixels > 0, a tile at
 * (or coarser than) the level the world's policy wants for it is drawn down to its leaves (the
 * policy sized them for the cut); LodPixels cuts only tiles held finer than wanted. */
SBR_API sbr_result SBR_RenderWorldCPU(const sbr_world* World, const sbr_world_camera* Camera,
                                      const sbr_render_options* Options, uint8_t* OutRGBA, float* OutDepth,
                                      sbr_render_stats* OutStats);

/* The resident tiles, for a GPU copy: each with its finest resident level and that level's scene
 * (voxel (0,0,0) of the scene is the tile's corner Tile x 2^TileLog2; one scene voxel is 2^Level
 * world voxels). With Out == NULL only *OutCount is set. */
typedef struct sbr_world_tile
{
    sbr_lvec3 Tile;
    uint32_t Level;
    uint32_t Dirty;       /* edited, not yet written to the store */
    const sbr_svo* Scene; /* read-only; see Thread safety */
} sbr_world_tile;
SBR_API sbr_result SBR_GetWorldTiles(const sbr_world* World, sbr_world_tile* Out, size_t Capacity, size_t* OutCount);

typedef enum sbr_world_change_kind
{
    SBR_WORLD_TILE_ADDED = 0,   /* a tile became resident, or its resident level changed: new scene */
    SBR_WORLD_TILE_REMOVED = 1, /* a tile was evicted */
    SBR_WORLD_TILE_EDITED = 2   /* an edit changed Block of the tile's full-resolution scene (one
                                   entry per block; Block UINT32_MAX: the root's place or the
                                   scene-wide attributes). An edit that re-laid the scene (a
                                   compaction) is reported as SBR_WORLD_TILE_ADDED instead */
} sbr_world_change_kind;

typedef struct sbr_world_change
{
    sbr_world_change_kind Kind;
    sbr_lvec3 Tile;
    uint32_t Level;
    uint32_t Block; /* SBR_WORLD_TILE_EDITED: the changed block (UINT32_MAX: the root); otherwise UINT32_MAX */
} sbr_world_change;
/* The changes since the last take, oldest first. With Out == NULL only *OutCount is set;
 * otherwise up to Capacity entries are written and removed (*OutCount: how many). */
SBR_API sbr_result SBR_TakeWorldChanges(sbr_world* World, sbr_world_change* Out, size_t Capacity, size_t* OutCount);

/* Built-in generators (any thread, any time; UserData static or the caller's parameters). */
/* The streamed-world benchmark's terrain, exactly: for p = x mod 65536, q = z mod 65536,
 * h = floor(96 + 40 sin(2 pi p/4096) cos(2 pi q/2048) + 16 sin(2 pi (p+q)/512)
 * + 6 sin(2 pi p/64) sin(2 pi q/128)) (evaluated left to right in double, 2 pi as one double);
 * voxel (x, y, z) occupied iff 0 <= y < h; colours by height: y < 70 sand (0.76, 0.70, 0.50),
 * y < 120 grass (0.30, 0.55, 0.25), else rock (0.50, 0.48, 0.45); a voxel with an empty face
 * neighbour (above, or beside it in a lower column; the floor y = 0 has nothing below it and
 * exposes nothing) takes the normalised gradient (-dh/dx, 1, -dh/dz) of the height field before
 * the floor at its column, an enclosed voxel +Y, so solid ground merges into coarse leaves.
 * Name "w8_terrain", parameters "". */
SBR_API sbr_world_generator SBR_W8TerrainGenerator(void);
/* h(x, z) of SBR_W8TerrainGenerator, for tests and checkers. */
SBR_API int64_t SBR_W8TerrainHeight(int64_t X, int64_t Z);
/* The fractal terrain of SBR_TerrainSampler, unbounded in x and z (value noise on a 64-bit
 * lattice, no repetition); Params->SceneSize sets the scale (0: 4096). Params must outlive the
 * world. Name "terrain"; Parameters is the parameters as canonical text, in a per-thread buffer
 * valid until this thread's next call (SBR_CreateWorld copies it). */
SBR_API sbr_world_generator SBR_TerrainWorldGenerator(const sbr_terrain_params* Params);

/* ---------------------------------------------------------------------------------------------
 * World stores: tiles baked ahead of time, and what a store holds
 *
 * A store folder holds manifest.txt (the generator's name and parameters, the tile size, the voxel
 * size, the attribute channels and the scene file format version, written once) and one scene
 * file per full-resolution tile, tile_<x>_<y>_<z>.sbr (tile indices), each written atomically.
 * A stored tile that fails its checks is renamed tile_<x>_<y>_<z>.sbr.corrupt-<n>, never
 * overwritten or deleted. Several processes may bake disjoint tiles into one store at once.
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_world_bake_result
{
    uint64_t Written;   /* tiles generated and written */
    uint64_t Skipped;   /* tiles the store held already, or edited tiles resident in the world */
    uint64_t Voxels;    /* voxels of the written tiles (coarse leaves count all their voxels) */
    double GenerateMs;  /* time spent generating (summed over threads) */
    double WriteMs;     /* time spent writing */
} sbr_world_bake_result;

/* Generate each of Tiles at full resolution from World's generator and write it to World's store
 * (SBR_ERROR_UNSUPPORTED without one), skipping tiles the store already holds (Overwrite = 1:
 * regenerate and replace them) and tiles resident with unsaved edits (never replaced). Runs on the
 * calling thread and the world's workers, within the world's budget; the tiles do not become
 * resident. Tiles outside the world's tile layers are SBR_ERROR_OUT_OF_RANGE (nothing written).
 * Stops at the first failure (the tiles written before it stay written; OutResult, optional,
 * counts them). Called from the world's main thread. */
SBR_API sbr_result SBR_BakeWorldTiles(sbr_world* World, const sbr_lvec3* Tiles, size_t Count, uint32_t Overwrite,
                                      sbr_world_bake_result* OutResult);

typedef struct sbr_world_store_info
{
    char Generator[128];      /* the manifest's fields (text cut to fit, NUL-terminated; Truncated) */
    char Parameters[1024];
    char Channels[128];
    uint32_t Truncated;       /* 1: a text field did not fit */
    uint32_t TileLog2;
    double VoxelSize;
    uint32_t FormatVersion;
    uint64_t Tiles;           /* tile files */
    uint64_t TileBytes;       /* their bytes */
    sbr_lvec3 TileMin, TileMax; /* the tile indices' bounds (inclusive; zero when Tiles = 0) */
    uint64_t CorruptFiles;    /* tiles set aside as corrupt (*.corrupt-<n>) */
    uint64_t OtherFiles;      /* anything else (a writer's temporaries, foreign files) */
    /* With Verify: tile files that fail to load (checksums, structure, another tile size or voxel
     * size than the manifest's). Verification only reads: nothing is renamed. */
    uint64_t BadTiles;
} sbr_world_store_info;

/* Read a store's manifest and count its files; Verify = 1 also loads every tile to check it (on
 * Threads threads; 0: all hardware threads). SBR_ERROR_IO when Folder is not a store (no folder,
 * no manifest), SBR_ERROR_CORRUPT for a damaged manifest. Any thread, any time; concurrent bakes
 * may add tiles meanwhile. */
SBR_API sbr_result SBR_GetWorldStoreInfo(const char* Folder, uint32_t Verify, uint32_t Threads,
                                         sbr_world_store_info* OutInfo);

/* ---------------------------------------------------------------------------------------------
 * World channels: the scene's attribute channels in every tile
 *
 * A world's tiles all have one channel table: the built-in colour and normal where the generator
 * has those samplers, then sbr_world_desc.Channels. Channel indices in the world calls (brush and
 * batch Values, the calls below, sbr_voxel_query_arrays.Channels) index that table. Every tile,
 * at every level, is built with the generator's value samplers: a coarse level is its full tile
 * cut at that depth, each channel's interior values its reduction (with user channels a coarse
 * level is cut from its full-resolution build, so it takes that tile's generation time). The
 * store's manifest names the table (name, type, components, reduction, default of each channel);
 * a store whose table differs, or a stored tile with another table, is refused.
 * The world has one material palette (the default entries until set), which the CPU and GPU
 * renders shade a "material" channel with, as for a scene (SBR_SetPalette). A store keeps it in a
 * file of its own, palette.sbr (a scene file holding an empty scene and the palette, checksummed
 * and written atomically as tiles are): SBR_CreateWorld loads it (no file: the default entries; a
 * damaged one is refused with SBR_ERROR_CORRUPT naming it, and left as it is), SBR_SaveWorld and
 * SBR_DestroyWorld write it when it changed.
 * ------------------------------------------------------------------------------------------- */
/* The world's channel count (*OutCount) and, with Out, up to Capacity entries of its table (as
 * SBR_GetChannelInfo; Bytes and UniformBlocks are 0). */
SBR_API sbr_result SBR_GetWorldChannels(const sbr_world* World, sbr_channel_info* Out, uint32_t Capacity,
                                        uint32_t* OutCount);
/* The index of the world's channel called Name; SBR_ERROR_INVALID_ARGUMENT when there is none. */
SBR_API sbr_result SBR_FindWorldChannel(const sbr_world* World, const char* Name, uint32_t* OutChannel);
/* SBR_InsertVoxelValues and SBR_PaintVoxelValues of one world voxel (the rules of
 * SBR_WorldInsertVoxel: the tile brought to full resolution, all or nothing). */
SBR_API sbr_result SBR_WorldInsertVoxelValues(sbr_world* World, sbr_lvec3 Voxel, const sbr_channel_value* Values,
                                              uint32_t Count);
SBR_API sbr_result SBR_WorldPaintVoxelValues(sbr_world* World, sbr_lvec3 Voxel, const sbr_channel_value* Values,
                                             uint32_t Count);
/* SBR_WorldQueryVoxel plus every channel's value (as SBR_QueryVoxelValues: Capacity >= the
 * world's channel count). */
SBR_API sbr_result SBR_WorldQueryVoxelValues(sbr_world* World, sbr_lvec3 Voxel, sbr_voxel_info* OutInfo,
                                             sbr_value* OutValues, uint32_t Capacity);
/* The world's palette (the rules and refusals of SBR_SetPalette / SBR_GetPalette). A change
 * re-shades the next frames, CPU and GPU; no tile changes. */
SBR_API sbr_result SBR_SetWorldPalette(sbr_world* World, uint32_t First, uint32_t Count, const sbr_palette_entry* Entries);
SBR_API sbr_result SBR_GetWorldPalette(const sbr_world* World, uint32_t First, uint32_t Count,
                                       sbr_palette_entry* OutEntries);

/* ---------------------------------------------------------------------------------------------
 * Worlds on the GPU: the resident tiles in a pool of GPU buffers, drawn by the GPU ray caster
 *
 * A world render data keeps a GPU copy of one world's resident tiles: their blocks in a pool of
 * storage buffers (several per heap, each within the storage buffer limit) and a tile table the
 * kernel walks (the tile grid in camera-relative coordinates, as SBR_RenderWorldCPU, then each
 * tile's octree). It follows the world through the world's change events (its own copy of them:
 * SBR_TakeWorldChanges is not affected): a newly resident tile, a new level or an edit uploads
 * only its blocks, an eviction frees pool space for reuse. Uploads are spread over calls by a
 * per-call byte budget; a tile is drawn at the level it had on the GPU until its new level is
 * fully uploaded, and a tile that has no level on the GPU yet is uploaded at once (never a hole).
 * An edit's blocks are sent together, in the call that first sees them.
 *
 * The render data belongs to the world it was created for (calls with another world fail) and
 * must be destroyed before it; its calls are made from the world's main thread.
 * ------------------------------------------------------------------------------------------- */
typedef struct sbr_world_render_data sbr_world_render_data;

typedef struct sbr_world_render_options
{
    sbr_render_data_options Render; /* the context, precision, debug output, buffer limit (0 here: 64 MiB
                                       buffers) and staging ring, as for a scene (NoBeam is ignored: worlds
                                       have no beam pass) */
    uint64_t UploadBudgetBytes;     /* bytes one update may send (0: 8 MiB); the sends also stop at half
                                       the world's UpdateBudgetMs of thread CPU time; tiles with no level
                                       on the GPU and edits go regardless, and a block is never split */
    uint64_t PoolBytes;             /* bytes of the pool's heaps together (node runs, records, far
                                       pointers; 0: 7/8 of the world's BudgetBytes), all allocated at
                                       creation and split between the heaps as the tiles resident then
                                       need them (each heap at most 8 buffers of the buffer limit); a
                                       tile that finds no room waits */
} sbr_world_render_options;

SBR_API sbr_result SBR_CreateWorldRenderData(const sbr_world* World, const sbr_world_render_options* Options,
                                             sbr_world_render_data** OutRenderData);
/* NULL is ignored. */
SBR_API void SBR_DestroyWorldRenderData(sbr_world_render_data* RenderData);

typedef struct sbr_world_gpu_stats
{
    uint64_t GpuBytes;        /* bytes of all the render data's GPU buffers (capacity) */
    uint64_t PoolBytes;       /* bytes the pool's heaps may hold (node blocks, records, far tables) */
    uint64_t PoolUsedBytes;   /* of PoolBytes, allocated to tiles (shown or being uploaded) */
    uint64_t PoolFreeBytes;   /* PoolBytes - PoolUsedBytes */
    uint64_t TilesShown;      /* tiles the kernel draws */
    uint64_t TilesPending;    /* tiles whose new level (or first one) is not fully uploaded yet */
    uint64_t TilesWaiting;    /* of those, tiles that found no room in the pool */
    /* Of the last update (SBR_UpdateWorldRenderData, or the one SBR_DrawWorld runs): */
    uint64_t BytesUploaded;
    uint64_t BlocksUploaded;
    uint64_t TilesCompleted;  /* tiles whose new level became the one drawn */
    uint64_t ChangesTaken;    /* world change events read */
    double UpdateMs;          /* thread CPU time of the update */
} sbr_world_gpu_stats;

/* SBR_UpdateWorldRenderData flags. */
#define SBR_WORLD_GPU_UPLOAD_ALL 1u /* no byte budget: send everything pending now */

/* Bring the GPU copy towards World's resident set: read its change events, free what was evicted,
 * send pending blocks within the budget (Flags 0 or SBR_WORLD_GPU_UPLOAD_ALL). OutStats optional. */
SBR_API sbr_result SBR_UpdateWorldRenderData(sbr_world_render_data* RenderData, const sbr_world* World, uint32_t Flags,
                                             sbr_world_gpu_stats* OutStats);
SBR_API sbr_result SBR_GetWorldRenderDataStats(const sbr_world_render_data* RenderData, sbr_world_gpu_stats* OutStats);

typedef struct sbr_world_frame_stats
{
    sbr_gpu_frame_stats Frame; /* the frame, as SBR_DrawRenderData's */
    sbr_world_gpu_stats Gpu;   /* the update before it and the pool after it */
} sbr_world_frame_stats;

/* One frame of the world as the GPU copy holds it: an update within the budget (as
 * SBR_UpdateWorldRenderData with Flags 0), then the ray casting of Camera (the pixel rays, shading
 * modes, level-of-detail rule, light, sky and shadow options of SBR_RenderWorldCPU; Threads is
 * ignored; SBR_SHADING_USER runs SBR_SetWorldRenderShader's function) into Target (as SBR_DrawRenderData: read back, depth,
 * cells in world voxels relative to the eye's tile corner, PNG, present). Once every resident tile
 * is uploaded, the image equals SBR_RenderWorldCPU's. Options, Target and OutStats are optional. */
SBR_API sbr_result SBR_DrawWorld(sbr_world_render_data* RenderData, const sbr_world* World, const sbr_world_camera* Camera,
                                 const sbr_render_options* Options, const sbr_gpu_target* Target,
                                 sbr_world_frame_stats* OutStats);

/* One-shot: the resident world rendered on the GPU into memory (as SBR_RenderWorldCPU, the same
 * arguments), every resident tile uploaded, through the current context if there is one, else a
 * temporary headless context. OutDepth and OutStats are optional. */
SBR_API sbr_result SBR_RenderWorldGPU(const sbr_world* World, const sbr_world_camera* Camera,
                                      const sbr_render_options* Options, uint8_t* OutRGBA, float* OutDepth,
                                      sbr_gpu_frame_stats* OutStats);

/* World channels on the GPU: the user shading of SBR_DrawWorld (SBR_SHADING_USER), as
 * SBR_SetRenderShader's for a scene (the same signature, SbrHit inputs and helpers; the channels
 * are the world's, SBR_CHANNEL_<name> its indices, sbr_palette the world's palette). SbrHit's
 * Position and Distance are world units, Position relative to the corner of the eye's tile (as
 * SBR_RenderWorldCPU gives its callback). Compiled at once (a compile error is
 * SBR_ERROR_INVALID_ARGUMENT naming the user's line; the previous shader stays); NULL removes it. */
SBR_API sbr_result SBR_SetWorldRenderShader(sbr_world_render_data* RenderData, const char* Source);

#ifdef __cplusplus
}
#endif

#endif /* SABRE_SABRE_H */
