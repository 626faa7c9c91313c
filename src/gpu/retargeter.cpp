// The batched Vulkan retargeter: plan tables uploaded once per plan, jobs packed into persistently
// mapped batch buffers, one compute dispatch series per submission (shaders/retarget.comp). Every
// solver runs in the kernel; a plan the kernel cannot hold (joint or chain counts, its loop budget,
// attachments) runs on the CPU, and add_plan says why (fallback_reason, the log).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <optional>
#include <thread>

#include <glm/gtc/quaternion.hpp>

#include "chainshift/gpu.h"
#include "plan_layout.h"
#include "plan_pack.h"
#include "shaders.h"
#include "vk_handles.h"

namespace chainshift::gpu {

namespace {

constexpr int kMaxChainNodes = CS_MAX_CHAIN_NODES;  // the kernel's private arrays (plan_layout.h)
constexpr int kMaxJoints = CS_MAX_JOINTS;           // per character
constexpr long long kLoopBudget = 16384;    // loop iterations per invocation; lavapipe stops at 65535
constexpr long long kGpuLoopBudget = 1LL << 22;  // on a GPU: well under a watchdog's seconds per dispatch
constexpr int kBindings = 7;
constexpr VkDeviceSize kTransformBytes = CS_TRANSFORM_SLOTS * sizeof(glm::vec4);

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

struct Push {
  std::int32_t job_count, first_group, group_count, unused;
};

// One dispatch: its workgroups and the kernel variant that runs them (CS_FEATURE_* bits).
struct Pass {
  Push push;
  int features = 0;
};

glm::vec4 q4(const glm::quat& q) { return {q.x, q.y, q.z, q.w}; }

// The bytes a uniform texel buffer of 16-byte texels (RGBA32F / RGBA32I) can address.
VkDeviceSize texel_range(const Context& ctx) {
  return static_cast<VkDeviceSize>(ctx.properties().limits.maxTexelBufferElements) * sizeof(glm::vec4);
}

// A buffer that keeps its contents' capacity and grows by doubling. With a texel format it is read
// as a uniform texel buffer through `view` (the kernel's inputs), else as a storage buffer.
struct GrowingBuffer {
  MappedBuffer buffer;
  BufferViewHandle view;
  VkFormat texel_format = VK_FORMAT_UNDEFINED;
  bool prefer_device_local = false;
  // True when the buffer was (re)created, so descriptors must be rewritten. Old contents are lost.
  bool reserve(VkDevice device, const Context& ctx, VkDeviceSize bytes) {
    bytes = std::max<VkDeviceSize>(bytes, 256);
    if (buffer && buffer.size() >= bytes) return false;
    VkDeviceSize size = buffer ? buffer.size() : 256;
    while (size < bytes) size *= 2;
    // A descriptor spans the whole buffer, so growth stops at the descriptor's range.
    const bool texels = texel_format != VK_FORMAT_UNDEFINED;
    const VkDeviceSize range = texels ? texel_range(ctx) : ctx.properties().limits.maxStorageBufferRange;
    if (size > range) size = std::max(bytes, range);
    if (size > range)
      throw Error("a batch buffer of " + std::to_string(bytes) + " bytes exceeds the device's " +
                  (texels ? "texel buffer range (maxTexelBufferElements)" : "storage buffer range"));
    view = BufferViewHandle();  // the view goes before its buffer
    buffer = MappedBuffer();    // release first: peak memory stays one buffer
    buffer = MappedBuffer(device, ctx.memory_properties(), ctx.properties().limits, size,
                          texels ? VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT : VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, prefer_device_local);
    if (texels) {
      auto vi = vk_struct<VkBufferViewCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO);
      vi.buffer = buffer.buffer();
      vi.format = texel_format;
      vi.offset = 0;
      vi.range = size / sizeof(glm::vec4) * sizeof(glm::vec4);
      VkBufferView v = VK_NULL_HANDLE;
      check(vkCreateBufferView(device, &vi, nullptr, &v), "vkCreateBufferView");
      view = BufferViewHandle(device, v);
    }
    return true;
  }
};

// The kernel reads bindings 0, 1 and 3 (plan tables, source frames) as uniform texel buffers.
constexpr VkFormat kTexelFormats[7] = {VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32G32B32A32_SINT, VK_FORMAT_UNDEFINED,
                                       VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_UNDEFINED,         VK_FORMAT_UNDEFINED,
                                       VK_FORMAT_UNDEFINED};
VkDescriptorType descriptor_type(int binding) {
  return kTexelFormats[binding] != VK_FORMAT_UNDEFINED ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER : VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
}

}  // namespace

struct VulkanRetargeter::Impl {
  Context& ctx;
  VkDevice device;
  RetargeterOptions options;

  struct PlanRecord {
    RetargetPlan plan;
    bool gpu = false;
    std::string reason;
    int header = 0;  // plan_i index of the header
    int features = 0;  // the kernel variant's CS_FEATURE_* bits (planting added per job)
  };
  std::vector<PlanRecord> plans;
  PlanTables tables;  // every GPU plan's packed tables (bindings 0 and 1)
  size_t uploaded_f = 0, uploaded_i = 0;  // host entries already in the device buffers
  std::vector<std::string> notes;
  RunStats stats;

  DescriptorSetLayoutHandle set_layout;
  PipelineLayoutHandle pipeline_layout;
  // One pipeline per kernel variant (CS_FEATURE_* bits, plan_layout.h), created at its first use.
  std::map<int, PipelineHandle> pipelines;
  DescriptorPoolHandle descriptor_pool;
  VkDescriptorSet set = VK_NULL_HANDLE;  // freed with the pool
  CommandPoolHandle command_pool;
  VkCommandBuffer command_buffer = VK_NULL_HANDLE;  // freed with the pool
  FenceHandle fence;
  bool in_flight = false;  // submitted and not yet waited for

  // Bindings 0..6: plan_f, plan_i, jobs, source local, source ancestor, target local, plant table.
  GrowingBuffer buffers[kBindings];
  bool descriptors_dirty = true;

  // Frames per workgroup, from the device's limits at pipeline creation: one subgroup on a CPU
  // implementation of Vulkan (lavapipe reports its vector width, 8 lanes of 256 bits; measured by
  // bench/throughput: 8 runs 1.5x the frames per second of 32, 2x of 64), two subgroups of a GPU
  // (64: two NVIDIA warps, one AMD wave64), within maxComputeWorkGroupSize / Invocations.
  int workgroup_size = 64;
  std::uint32_t subgroup_size = 0;  // 0: the device did not say (Vulkan 1.0)
  // Loop iterations one invocation may run: lavapipe stops a shader's loops silently after 65535
  // (kLoopBudget keeps a margin); a GPU has no such limit, only the driver's watchdog on long
  // dispatches, so its budget is large.
  long long loop_budget = kLoopBudget;

  static int choose_workgroup_size(const Context& c, std::uint32_t subgroup) {
    const VkPhysicalDeviceLimits& l = c.properties().limits;
    const long long cap = std::min<long long>(l.maxComputeWorkGroupSize[0], l.maxComputeWorkGroupInvocations);
    long long size = c.is_cpu_device() ? (subgroup > 0 ? subgroup : 8) : (subgroup > 0 ? 2LL * subgroup : 64);
    size = std::clamp<long long>(size, 1, std::max<long long>(1, cap));
    return static_cast<int>(size);
  }

  static std::uint32_t query_subgroup_size(const Context& c) {
    if (c.properties().apiVersion < VK_API_VERSION_1_1) return 0;
    VkPhysicalDeviceSubgroupProperties sub{};
    sub.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES;
    VkPhysicalDeviceProperties2 p2{};
    p2.sType = VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2;
    p2.pNext = &sub;
    vkGetPhysicalDeviceProperties2(c.physical_device(), &p2);
    return sub.subgroupSize;
  }

  Impl(Context& context, RetargeterOptions o) : ctx(context), device(context.device()), options(std::move(o)) {
    subgroup_size = query_subgroup_size(ctx);
    workgroup_size = choose_workgroup_size(ctx, subgroup_size);
    if (!ctx.is_cpu_device()) loop_budget = kGpuLoopBudget;
    if (!options.log) options.log = [](const std::string& m) { std::fprintf(stderr, "chainshift: %s\n", m.c_str()); };
    buffers[0].prefer_device_local = buffers[1].prefer_device_local = true;
    for (int b = 0; b < kBindings; ++b) buffers[b].texel_format = kTexelFormats[b];
    create_layouts();
    create_commands();
    for (int b = 0; b < kBindings; ++b) reserve(b, 256);
    write_descriptors();
    try {
      warm_up();
    } catch (...) {
      // ~Impl does not run for a constructor that throws: nothing may stay in flight.
      if (in_flight) {
        VkFence f = fence.get();
        vkWaitForFences(device, 1, &f, VK_TRUE, UINT64_MAX);
      }
      throw;
    }
  }

  ~Impl() {
    // Nothing may be in flight when the objects go: run() always waits, but an exception between
    // submit and wait must not leave work running on destroyed buffers.
    if (in_flight) {
      VkFence f = fence.get();
      vkWaitForFences(device, 1, &f, VK_TRUE, UINT64_MAX);
    }
  }

  void say(const std::string& m) {
    notes.push_back(m);
    options.log(m);
  }

  void create_layouts() {
    VkDescriptorSetLayoutBinding bindings[kBindings];
    for (int b = 0; b < kBindings; ++b) {
      bindings[b] = {};
      bindings[b].binding = static_cast<std::uint32_t>(b);
      bindings[b].descriptorType = descriptor_type(b);
      bindings[b].descriptorCount = 1;
      bindings[b].stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    }
    auto dl = vk_struct<VkDescriptorSetLayoutCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
    dl.bindingCount = kBindings;
    dl.pBindings = bindings;
    VkDescriptorSetLayout layout = VK_NULL_HANDLE;
    check(vkCreateDescriptorSetLayout(device, &dl, nullptr, &layout), "vkCreateDescriptorSetLayout");
    set_layout = DescriptorSetLayoutHandle(device, layout);

    VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(Push)};
    auto pl = vk_struct<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
    pl.setLayoutCount = 1;
    pl.pSetLayouts = &layout;
    pl.pushConstantRangeCount = 1;
    pl.pPushConstantRanges = &range;
    VkPipelineLayout playout = VK_NULL_HANDLE;
    check(vkCreatePipelineLayout(device, &pl, nullptr, &playout), "vkCreatePipelineLayout");
    pipeline_layout = PipelineLayoutHandle(device, playout);

    create_descriptor_set();
  }

  // The kernel with the code of `features` only (specialization constant 1), compiled now.
  VkPipeline pipeline_for(int features) {
    if (auto it = pipelines.find(features); it != pipelines.end()) return it->second.get();
    const auto code = retarget_shader_spirv();
    auto sm = vk_struct<VkShaderModuleCreateInfo>(VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO);
    sm.codeSize = code.size_bytes();
    sm.pCode = code.data();
    VkShaderModule module = VK_NULL_HANDLE;
    check(vkCreateShaderModule(device, &sm, nullptr, &module), "vkCreateShaderModule (retarget.comp)");
    const ShaderModuleHandle shader(device, module);  // only needed until the pipeline exists

    auto cp = vk_struct<VkComputePipelineCreateInfo>(VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO);
    cp.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
    cp.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    cp.stage.module = module;
    cp.stage.pName = "main";
    // local_size_x (constant_id 0): see the shader. lavapipe reports its vector width as the subgroup size.
    // constant_id 1: the features the variant holds.
    const VkSpecializationMapEntry entries[2] = {{0, 0, sizeof(std::uint32_t)}, {1, sizeof(std::uint32_t), sizeof(std::int32_t)}};
    const std::uint32_t values[2] = {static_cast<std::uint32_t>(workgroup_size), static_cast<std::uint32_t>(features)};
    const VkSpecializationInfo spec{2, entries, sizeof values, values};
    cp.stage.pSpecializationInfo = &spec;
    cp.layout = pipeline_layout.get();
    VkPipeline p = VK_NULL_HANDLE;
    check(vkCreateComputePipelines(device, ctx.pipeline_cache(), 1, &cp, nullptr, &p), "vkCreateComputePipelines (retarget.comp)");
    return pipelines.emplace(features, PipelineHandle(device, p)).first->second.get();
  }

  void create_descriptor_set() {
    const VkDescriptorSetLayout layout = set_layout.get();

    VkDescriptorPoolSize sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 0}, {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, 0}};
    for (int b = 0; b < kBindings; ++b) ++sizes[descriptor_type(b) == VK_DESCRIPTOR_TYPE_STORAGE_BUFFER ? 0 : 1].descriptorCount;
    auto dp = vk_struct<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    dp.maxSets = 1;
    dp.poolSizeCount = 2;
    dp.pPoolSizes = sizes;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    check(vkCreateDescriptorPool(device, &dp, nullptr, &pool), "vkCreateDescriptorPool");
    descriptor_pool = DescriptorPoolHandle(device, pool);
    auto da = vk_struct<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
    da.descriptorPool = pool;
    da.descriptorSetCount = 1;
    da.pSetLayouts = &layout;
    check(vkAllocateDescriptorSets(device, &da, &set), "vkAllocateDescriptorSets");
  }

  void create_commands() {
    auto ci = vk_struct<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
    ci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    ci.queueFamilyIndex = ctx.queue_family();
    VkCommandPool pool = VK_NULL_HANDLE;
    check(vkCreateCommandPool(device, &ci, nullptr, &pool), "vkCreateCommandPool");
    command_pool = CommandPoolHandle(device, pool);
    auto ai = vk_struct<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
    ai.commandPool = pool;
    ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    ai.commandBufferCount = 1;
    check(vkAllocateCommandBuffers(device, &ai, &command_buffer), "vkAllocateCommandBuffers");
    auto fi = vk_struct<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
    VkFence f = VK_NULL_HANDLE;
    check(vkCreateFence(device, &fi, nullptr, &f), "vkCreateFence");
    fence = FenceHandle(device, f);
  }

  // The host's output range while a batch staged with one is pending (binding 5 points there).
  std::optional<HostOutput> host_output;
  VkDeviceSize host_output_bytes = 0;

  void write_descriptors() {
    VkDescriptorBufferInfo infos[kBindings];
    VkBufferView views[kBindings] = {};
    VkWriteDescriptorSet writes[kBindings];
    for (int b = 0; b < kBindings; ++b) {
      infos[b] = {buffers[b].buffer.buffer(), 0, VK_WHOLE_SIZE};
      if (b == 5 && host_output) infos[b] = {host_output->buffer, host_output->offset, host_output_bytes};
      writes[b] = vk_struct<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
      writes[b].dstSet = set;
      writes[b].dstBinding = static_cast<std::uint32_t>(b);
      writes[b].descriptorCount = 1;
      writes[b].descriptorType = descriptor_type(b);
      if (descriptor_type(b) == VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER) views[b] = buffers[b].view.get(), writes[b].pTexelBufferView = &views[b];
      else writes[b].pBufferInfo = &infos[b];
    }
    vkUpdateDescriptorSets(device, kBindings, writes, 0, nullptr);
    descriptors_dirty = false;
  }

  // The first dispatch of a pipeline compiles it on lavapipe (40-500 ms): the imitation-only
  // variant now, with no work (a kernel that cannot be built fails create()); the others at the
  // first run that needs them.
  void warm_up() {
    submit_own({Pass{Push{0, 0, 0, 0}, 0}}, 1);
    wait();
  }

  // Records the pipeline, one dispatch per pass (passes write disjoint outputs: no barrier between
  // them) and a final barrier that makes the outputs visible to the host.
  void record_commands(VkCommandBuffer cmd, const std::vector<Pass>& passes, int groups_of_empty, bool to_host_buffer = false) {
    if (passes.empty()) return;  // nothing staged: no dispatch, no descriptor set bound
    if (to_host_buffer) {
      // The host's buffer: earlier commands of the host (reads of the last poses, a fill) come first.
      auto before = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
      before.srcAccessMask = VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_MEMORY_WRITE_BIT;
      before.dstAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1, &before, 0, nullptr, 0,
                           nullptr);
    }
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_layout.get(), 0, 1, &set, 0, nullptr);
    int bound = -1;
    for (const Pass& pass : passes) {
      if (pass.features != bound) vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline_for(pass.features));
      bound = pass.features;
      vkCmdPushConstants(cmd, pipeline_layout.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(Push), &pass.push);
      vkCmdDispatch(cmd, static_cast<std::uint32_t>(pass.push.group_count > 0 ? pass.push.group_count : groups_of_empty), 1, 1);
    }
    auto mb = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
    if (to_host_buffer) {
      // The host's buffer: whatever the host records next (skinning, a copy, a host read) sees it.
      mb.dstAccessMask = VK_ACCESS_MEMORY_READ_BIT | VK_ACCESS_HOST_READ_BIT;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT | VK_PIPELINE_STAGE_HOST_BIT, 0,
                           1, &mb, 0, nullptr, 0, nullptr);
      return;
    }
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
  }

  // Records into the retargeter's own command buffer and submits it on the context's queue.
  void submit_own(const std::vector<Pass>& passes, int groups_of_empty) {
    if (in_flight) wait();
    check(vkResetCommandBuffer(command_buffer, 0), "vkResetCommandBuffer");
    auto bi = vk_struct<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
    bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(command_buffer, &bi), "vkBeginCommandBuffer");
    record_commands(command_buffer, passes, groups_of_empty);
    check(vkEndCommandBuffer(command_buffer), "vkEndCommandBuffer");
    VkFence f = fence.get();
    check(vkResetFences(device, 1, &f), "vkResetFences");
    auto si = vk_struct<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
    si.commandBufferCount = 1;
    si.pCommandBuffers = &command_buffer;
    check(vkQueueSubmit(ctx.queue(), 1, &si, f), "vkQueueSubmit");
    in_flight = true;
  }

  void wait() {
    if (!in_flight) return;
    VkFence f = fence.get();
    in_flight = false;
    check(vkWaitForFences(device, 1, &f, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  }

  // ---- plans ----

  int add_plan(const RetargetPlan& plan) {
    if (Status valid = validate(plan); !valid) throw valid.error();
    PlanRecord rec;
    rec.plan = plan;
    const int index = static_cast<int>(plans.size());

    // What the kernel cannot run: the plan's resolved settings say which chains solve, and how.
    if (!plan.attachments.empty() && rec.reason.empty())
      rec.reason = "the target has limbs attached across an offset that is no bone (the GPU kernel does not move them yet)";
    if ((plan.source_joints > kMaxJoints || plan.target_joints > kMaxJoints) && rec.reason.empty())
      rec.reason = "the characters have " + std::to_string(plan.source_joints) + " and " + std::to_string(plan.target_joints) +
                   " joints; the GPU kernel holds at most " + std::to_string(kMaxJoints) + " per character";
    for (const auto& chain : plan.ik_chains) {
      if (!chain.solve) continue;
      if (chain.count > kMaxChainNodes && rec.reason.empty())
        rec.reason = "chain '" + chain.name + "' has " + std::to_string(chain.count) + " IK nodes; the GPU kernel holds at most " +
                     std::to_string(kMaxChainNodes);
    }
    const bool foot_contact = plan.root_rules.foot_contact;

    // Loop iterations of one invocation (every loop of the shader, worst case).
    auto refresh_cost = [&](int j) { return 1LL + (plan.target_subtree_last[j] - j); };
    long long loops = 32 + plan.source_joints + plan.target_joints + static_cast<long long>(plan.ik_chains.size());
    bool solves = false;
    for (const auto& chain : plan.ik_chains) solves = solves || chain.solve;
    const int groundings = foot_contact ? (solves ? 2 : 1) : 0;  // before IK, and again after it
    long long controls_cost = 0;
    for (const auto& c : plan.controls) controls_cost += refresh_cost(c.joint);
    loops += controls_cost * (1 + groundings);
    loops += groundings * (static_cast<long long>(plan.source_feet.size() + plan.target_feet.size()) + refresh_cost(plan.target_pelvis));
    for (const auto& chain : plan.ik_chains) {
      if (!chain.solve) continue;
      const long long n = chain.count;
      // Per iteration: FABRIK 2n + 1; CCD n + n(n + 1)/2; Jacobian DLS 4x the iterations of 2n + n(n + 1)/2.
      const long long it = std::max(0, chain.iterations);
      const long long per_iteration = chain.solver == Solver::kCcd ? n + n * (n + 1) / 2
                                      : chain.solver == Solver::kJacobian ? 4 * (2 * n + n * (n + 1) / 2)
                                                                           : 2 * n + 1;
      loops += 3 * n + it * per_iteration;
      for (int q = 0; q + 1 < n; ++q) loops += refresh_cost(plan.ik_joints[chain.first + q]);
    }
    if (loops > loop_budget && rec.reason.empty())
      rec.reason = "one frame needs about " + std::to_string(loops) + " shader loop iterations, over the GPU kernel's budget of " +
                   std::to_string(loop_budget) + (ctx.is_cpu_device() ? " on a CPU implementation (lavapipe stops loops at 65535)" : "");
    if (!rec.reason.empty()) {
      say("plan " + std::to_string(index) + " runs on the CPU: " + rec.reason);
      plans.push_back(std::move(rec));
      return index;
    }
    rec.gpu = true;
    rec.features = (plan.same_rig ? CS_FEATURE_SAME_RIG : 0) | (foot_contact ? CS_FEATURE_FOOT_CONTACT : 0) |
                   (plan.controls.empty() ? 0 : CS_FEATURE_CONTROLS);
    for (const auto& chain : plan.ik_chains)
      if (chain.solve)
        rec.features |= chain.solver == Solver::kCcd ? CS_FEATURE_CCD : chain.solver == Solver::kJacobian ? CS_FEATURE_JACOBIAN : CS_FEATURE_FABRIK;
    rec.header = pack_plan(plan, tables);
    plans.push_back(std::move(rec));
    return index;
  }

  void clear_plans() {
    if (staged) throw Error("VulkanRetargeter::clear_plans: a staged batch awaits collect()");
    wait();
    plans.clear();
    notes.clear();
    tables.f.clear();
    tables.i.clear();
    uploaded_f = uploaded_i = 0;
  }

  // Copies the plan tables added since the last upload (all of them when a buffer had to grow).
  void upload_plans() {
    const VkDeviceSize fbytes = tables.f.size() * sizeof(glm::vec4), ibytes = tables.i.size() * sizeof(glm::ivec4);
    if (reserve(0, fbytes)) uploaded_f = 0;
    if (reserve(1, ibytes)) uploaded_i = 0;
    if (uploaded_f < tables.f.size()) {
      std::memcpy(static_cast<glm::vec4*>(buffers[0].buffer.data()) + uploaded_f, tables.f.data() + uploaded_f,
                  (tables.f.size() - uploaded_f) * sizeof(glm::vec4));
      buffers[0].buffer.flush(uploaded_f * sizeof(glm::vec4), (tables.f.size() - uploaded_f) * sizeof(glm::vec4));
      uploaded_f = tables.f.size();
    }
    if (uploaded_i < tables.i.size()) {
      std::memcpy(static_cast<glm::ivec4*>(buffers[1].buffer.data()) + uploaded_i, tables.i.data() + uploaded_i,
                  (tables.i.size() - uploaded_i) * sizeof(glm::ivec4));
      buffers[1].buffer.flush(uploaded_i * sizeof(glm::ivec4), (tables.i.size() - uploaded_i) * sizeof(glm::ivec4));
      uploaded_i = tables.i.size();
    }
  }

  // Grows buffer `b` to hold `bytes` (contents lost when it grows); true when it was recreated.
  bool reserve(int b, VkDeviceSize bytes) {
    if (!buffers[b].reserve(device, ctx, bytes)) return false;
    descriptors_dirty = true;  // stays set until written, even if a later reserve throws
    return true;
  }

  // ---- runs ----

  struct Resolved {
    int plan, first, count;
    const DenseClip* source;
    const std::vector<FootContact>* contacts;  // null when they plant nothing on this plan
  };

  // The kernel variant a job runs on: its plan's features, and planting when it has a plant table.
  int job_features(const Resolved& r) const { return plans[r.plan].features | (r.contacts ? CS_FEATURE_PLANT : 0); }

  DenseClip output_for(const Resolved& r) const {
    const RetargetPlan& p = plans[r.plan].plan;
    DenseClip out;
    out.frames = r.count;
    out.joints = p.target_joints;
    out.times.assign(r.source->times.begin() + r.first, r.source->times.begin() + r.first + r.count);
    out.local.resize(static_cast<size_t>(r.count) * p.target_joints);
    out.ancestor_world.assign(r.count, p.target_ancestor[0]);
    return out;
  }

  void run_cpu(const Resolved& r, DenseClip& out) const {
    const PlanRecord& rec = plans[r.plan];
    const int nt = rec.plan.target_joints;
    if (r.contacts) {
      // A landing point comes from a contact's first frame, which may lie before the job's frames:
      // the whole clip, then the job's part of it.
      DenseClip all = retarget_clip(rec.plan, *r.source, 0, r.contacts).take();  // plan and clip checked by add_plan, make_batch
      std::copy(all.local.begin() + static_cast<ptrdiff_t>(r.first) * nt, all.local.begin() + static_cast<ptrdiff_t>(r.first + r.count) * nt,
                out.local.begin());
      return;
    }
    int workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    workers = std::max(1, std::min(workers, r.count / 16 + 1));
    auto work = [&](int w) {
      FrameScratch scratch;
      scratch.reserve(rec.plan);
      for (int f = w; f < r.count; f += workers)
        (void)retarget_frame(rec.plan, r.source->frame(r.first + f), r.source->ancestor_world[r.first + f],
                             {out.local.data() + static_cast<size_t>(f) * nt, static_cast<size_t>(nt)}, scratch);  // sizes checked by make_batch
    };
    if (workers == 1) {
      work(0);
      return;
    }
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) pool.emplace_back(work, w);
    for (auto& t : pool) t.join();
  }

  // A validated batch: outputs allocated, GPU jobs grouped into submissions.
  struct Batch {
    std::vector<Resolved> resolved;
    std::vector<DenseClip> out;
    std::vector<size_t> cpu_jobs;
    std::vector<std::vector<size_t>> chunks;  // GPU jobs per submission
  };

  Batch make_batch(const std::vector<Job>& jobs) {
    stats = RunStats{};
    stats.jobs = static_cast<int>(jobs.size());
    Batch batch;
    std::vector<Resolved>& resolved = batch.resolved;
    resolved.reserve(jobs.size());
    for (size_t k = 0; k < jobs.size(); ++k) {
      const Job& j = jobs[k];
      const std::string where = "job " + std::to_string(k) + ": ";
      if (j.plan < 0 || j.plan >= static_cast<int>(plans.size())) throw Error(where + "unknown plan " + std::to_string(j.plan));
      if (!j.source) throw Error(where + "no source clip");
      const DenseClip& s = *j.source;
      const RetargetPlan& p = plans[j.plan].plan;
      if (s.joints != p.source_joints)
        throw Error(where + "source clip has " + std::to_string(s.joints) + " joints, the plan's source has " +
                    std::to_string(p.source_joints));
      if (s.local.size() != static_cast<size_t>(s.frames) * s.joints || s.ancestor_world.size() != static_cast<size_t>(s.frames) ||
          s.times.size() != static_cast<size_t>(s.frames))
        throw Error(where + "source clip arrays do not match its " + std::to_string(s.frames) + " frames");
      // No int sums before the range is known to fit (first_frame near INT_MAX must not wrap).
      if (j.first_frame < 0 || j.first_frame > s.frames)
        throw Error(where + "first frame " + std::to_string(j.first_frame) + " outside the clip's " + std::to_string(s.frames));
      const int count = j.frame_count < 0 ? s.frames - j.first_frame : j.frame_count;
      if (count > s.frames - j.first_frame)
        throw Error(where + "frames [" + std::to_string(j.first_frame) + ", " +
                    std::to_string(static_cast<long long>(j.first_frame) + count) + ") outside the clip's " + std::to_string(s.frames));
      const bool planted = j.contacts && plants(p, *j.contacts);
      resolved.push_back({j.plan, j.first_frame, count, j.source, planted ? j.contacts : nullptr});
    }
    batch.out.resize(resolved.size());
    for (size_t k = 0; k < resolved.size(); ++k) batch.out[k] = output_for(resolved[k]);

    std::vector<size_t> gpu_jobs;
    for (size_t k = 0; k < resolved.size(); ++k) {
      if (resolved[k].count == 0) continue;
      (plans[resolved[k].plan].gpu ? gpu_jobs : batch.cpu_jobs).push_back(k);
    }
    stats.gpu_jobs = static_cast<int>(gpu_jobs.size());
    stats.cpu_jobs = static_cast<int>(batch.cpu_jobs.size());
    std::map<int, int> cpu_plans;  // plan -> jobs
    for (size_t k : batch.cpu_jobs) ++cpu_plans[resolved[k].plan];
    for (const auto& [plan, count] : cpu_plans)
      say(std::to_string(count) + (count == 1 ? " job" : " jobs") + " of plan " + std::to_string(plan) +
          " run on the CPU, not the GPU: " + plans[plan].reason);

    // Submissions: as many GPU jobs per submission as the buffer limits allow.
    const VkDeviceSize limit = std::min<VkDeviceSize>(ctx.properties().limits.maxStorageBufferRange, VkDeviceSize{1} << 30);
    const VkDeviceSize texel_limit = std::min(limit, texel_range(ctx));  // the source frames are texels
    // The bytes counted are the bytes stage_chunk() uploads: each job's own source frames and
    // ancestors, its plant table, and its outputs.
    VkDeviceSize src_bytes = 0, anc_bytes = 0, out_bytes = 0, plant_bytes = 0;
    for (size_t k : gpu_jobs) {
      const Resolved& r = resolved[k];
      const RetargetPlan& plan = plans[r.plan].plan;
      const VkDeviceSize s = static_cast<VkDeviceSize>(r.count) * r.source->joints * kTransformBytes;
      const VkDeviceSize a = static_cast<VkDeviceSize>(r.count) * sizeof(glm::mat4);
      const VkDeviceSize o = static_cast<VkDeviceSize>(r.count) * plan.target_joints * kTransformBytes;
      VkDeviceSize p = 0;
      if (r.contacts) {
        p = static_cast<VkDeviceSize>(r.count) * sizeof(glm::vec4);  // the body's shift
        for (const auto& chain : plan.ik_chains) p += chain.solve ? static_cast<VkDeviceSize>(r.count) * sizeof(glm::vec4) : 0;
      }
      if (s > texel_limit || a > limit || o > limit || p > limit)
        throw Error("job " + std::to_string(k) + ": " + std::to_string(std::max({s, a, o, p})) +
                    " bytes of frames exceed the device's storage or texel buffer range; split the job");
      if (batch.chunks.empty() || src_bytes + s > texel_limit || anc_bytes + a > limit || out_bytes + o > limit || plant_bytes + p > limit) {
        batch.chunks.emplace_back();
        src_bytes = anc_bytes = out_bytes = plant_bytes = 0;
      }
      batch.chunks.back().push_back(k);
      src_bytes += s;
      anc_bytes += a;
      out_bytes += o;
      plant_bytes += p;
    }
    // Jobs of one kernel variant next to each other: one pipeline per run of them.
    for (auto& chunk : batch.chunks)
      std::stable_sort(chunk.begin(), chunk.end(), [&](size_t a, size_t b) { return job_features(resolved[a]) < job_features(resolved[b]); });
    return batch;
  }

  std::vector<DenseClip> run(const std::vector<Job>& jobs) {
    if (staged) throw Error("VulkanRetargeter::run: a staged batch awaits collect()");
    Batch batch = make_batch(jobs);
    bool cpu_done = false;
    try {
      for (const auto& chunk : batch.chunks) {
        submit_own(stage_chunk(batch.resolved, chunk), 1);
        const auto t0 = Clock::now();
        // The CPU-fallback jobs run while the first submission is on the device.
        if (!cpu_done) run_cpu_jobs(batch.resolved, batch.cpu_jobs, batch.out), cpu_done = true;
        wait();
        stats.gpu_ms += ms_since(t0);
        collect_chunk(batch.resolved, chunk, batch.out);
      }
    } catch (...) {
      try {
        wait();  // never leave work in flight on buffers the next run may reallocate
      } catch (...) {
      }
      throw;
    }
    if (!cpu_done) run_cpu_jobs(batch.resolved, batch.cpu_jobs, batch.out);
    return std::move(batch.out);
  }

  // ---- the host records and submits ----

  std::optional<Batch> staged;
  std::vector<Pass> staged_passes;

  VkDeviceSize output_bytes(const std::vector<Job>& jobs) const {
    VkDeviceSize bytes = 0;
    for (size_t k = 0; k < jobs.size(); ++k) {
      const Job& j = jobs[k];
      if (j.plan < 0 || j.plan >= static_cast<int>(plans.size()) || !j.source)
        throw Error("VulkanRetargeter::output_bytes: job " + std::to_string(k) + " has no plan or source");
      const long long count = j.frame_count < 0 ? static_cast<long long>(j.source->frames) - j.first_frame : j.frame_count;
      bytes += static_cast<VkDeviceSize>(std::max(0LL, count)) * plans[j.plan].plan.target_joints * kTransformBytes;
    }
    return bytes;
  }

  void stage(const std::vector<Job>& jobs, const HostOutput* host) {
    if (staged) throw Error("VulkanRetargeter::stage: the previous staged batch was not collected");
    wait();
    Batch batch = make_batch(jobs);
    if (batch.chunks.size() > 1)
      throw Error("VulkanRetargeter::stage: the batch needs " + std::to_string(batch.chunks.size()) +
                  " submissions (storage buffer range); split it or use run()");
    if (host) {
      const std::string what = "VulkanRetargeter::stage with a host output buffer: ";
      if (!batch.cpu_jobs.empty())
        throw Error(what + "job " + std::to_string(batch.cpu_jobs.front()) + "'s plan runs on the CPU (" +
                    plans[batch.resolved[batch.cpu_jobs.front()].plan].reason + ")");
      if (host->buffer == VK_NULL_HANDLE) throw Error(what + "null VkBuffer");
      const VkDeviceSize align = ctx.properties().limits.minStorageBufferOffsetAlignment;
      if (align > 0 && host->offset % align != 0)
        throw Error(what + "offset " + std::to_string(host->offset) + " is not a multiple of minStorageBufferOffsetAlignment (" +
                    std::to_string(align) + ")");
      const VkDeviceSize bytes = output_bytes(jobs);
      if (bytes == 0) throw Error(what + "the jobs have no frames");
      if (host->size != VK_WHOLE_SIZE && host->size < bytes)
        throw Error(what + "the range holds " + std::to_string(host->size) + " bytes, the outputs need " + std::to_string(bytes));
      host_output = *host;
      host_output_bytes = bytes;
      descriptors_dirty = true;
    }
    try {
      staged_passes = batch.chunks.empty() ? std::vector<Pass>{} : stage_chunk(batch.resolved, batch.chunks[0]);
    } catch (...) {
      release_host_output();
      throw;
    }
    staged = std::move(batch);
  }

  // Binding 5 back to the retargeter's own output buffer (written before the next dispatch).
  void release_host_output() {
    if (!host_output) return;
    host_output.reset();
    host_output_bytes = 0;
    descriptors_dirty = true;
  }

  void record(VkCommandBuffer cmd) {
    if (!staged) throw Error("VulkanRetargeter::record: nothing staged");
    record_commands(cmd, staged_passes, 1, host_output.has_value());
  }

  std::vector<DenseClip> collect() {
    if (!staged) throw Error("VulkanRetargeter::collect: nothing staged");
    Batch batch = std::move(*staged);
    staged.reset();
    if (host_output) {
      release_host_output();  // the outputs are in the host's buffer
      return {};
    }
    run_cpu_jobs(batch.resolved, batch.cpu_jobs, batch.out);
    if (!batch.chunks.empty()) collect_chunk(batch.resolved, batch.chunks[0], batch.out);
    return std::move(batch.out);
  }

  void run_cpu_jobs(const std::vector<Resolved>& resolved, const std::vector<size_t>& cpu_jobs, std::vector<DenseClip>& out) {
    const auto t0 = Clock::now();
    for (size_t k : cpu_jobs) {
      run_cpu(resolved[k], out[k]);
      stats.cpu_frames += resolved[k].count;
    }
    stats.cpu_ms += ms_since(t0);
  }

  // Output base (transforms) of each job of the staged chunk, for collect_chunk().
  std::vector<VkDeviceSize> out_base;

  // Uploads the plans (when new), the job table and the source frames of one submission; returns
  // its passes.
  std::vector<Pass> stage_chunk(const std::vector<Resolved>& resolved, const std::vector<size_t>& chunk) {
    const auto t0 = Clock::now();
    upload_plans();
    // Each job's source frames, in job order (what make_batch() sized the chunk by).
    std::vector<VkDeviceSize> src_base, anc_base;
    VkDeviceSize src_transforms = 0, anc_count = 0;
    for (size_t k : chunk) {
      const Resolved& r = resolved[k];
      src_base.push_back(src_transforms);
      anc_base.push_back(anc_count);
      src_transforms += static_cast<VkDeviceSize>(r.count) * r.source->joints;
      anc_count += static_cast<VkDeviceSize>(r.count);
    }
    // Each planting job's table: its frames' rows of plant_targets(), the chains the plan packs.
    std::vector<glm::vec4> plant;
    std::vector<int> plant_base(chunk.size(), CS_NO_PLANT);
    for (size_t c = 0; c < chunk.size(); ++c) {
      const Resolved& r = resolved[chunk[c]];
      if (!r.contacts) continue;
      const RetargetPlan& p = plans[r.plan].plan;
      const std::vector<glm::vec4> table = plant_targets(p, *r.source, *r.contacts);
      const size_t nc = p.ik_chains.size();
      if (plant.size() > 0x7fffffff - static_cast<size_t>(r.count) * (nc + 1)) throw Error("batch too large for 32-bit shader indices; split it");
      plant_base[c] = static_cast<int>(plant.size());
      // Per frame: pack_plan's chains (those that solve), then the body's shift.
      for (int f = r.first; f < r.first + r.count; ++f) {
        const glm::vec4* row = table.data() + static_cast<size_t>(f) * plant_row(p);
        for (size_t ci = 0; ci < nc; ++ci)
          if (p.ik_chains[ci].solve) plant.push_back(row[ci]);
        plant.push_back(row[nc]);
      }
    }
    out_base.clear();
    VkDeviceSize out_transforms = 0;
    long long groups = 0;
    std::vector<glm::ivec4> job_table;  // CS_JOB_SLOTS per job (plan_layout.h)
    for (size_t c = 0; c < chunk.size(); ++c) {
      const Resolved& r = resolved[chunk[c]];
      const PlanRecord& rec = plans[r.plan];
      const VkDeviceSize src = src_base[c], anc = anc_base[c];
      if (src > 0x7fffffff / CS_TRANSFORM_SLOTS || out_transforms > 0x7fffffff / CS_TRANSFORM_SLOTS || groups + r.count > 0x7fffffff)
        throw Error("batch too large for 32-bit shader indices; split it");
      job_table.push_back(glm::ivec4(rec.header, static_cast<int>(src), static_cast<int>(out_transforms), static_cast<int>(groups)));
      job_table.push_back(glm::ivec4(r.count, static_cast<int>(anc), plant_base[c], 0));
      out_base.push_back(out_transforms);
      out_transforms += static_cast<VkDeviceSize>(r.count) * rec.plan.target_joints;
      groups += (r.count + workgroup_size - 1) / workgroup_size;  // a workgroup holds frames of one job only
      stats.gpu_frames += r.count;
    }
    // Passes: at most the device's workgroup count per dispatch (and the option's).
    long long per_pass = ctx.properties().limits.maxComputeWorkGroupCount[0];
    if (options.max_groups_per_pass > 0) per_pass = std::min<long long>(per_pass, options.max_groups_per_pass);

    reserve(2, job_table.size() * sizeof(glm::ivec4));
    reserve(3, src_transforms * kTransformBytes);
    reserve(4, anc_count * sizeof(glm::mat4));
    if (!host_output) reserve(5, out_transforms * kTransformBytes);  // else the outputs go to the host's buffer
    reserve(6, plant.size() * sizeof(glm::vec4));
    if (descriptors_dirty) write_descriptors();

    std::memcpy(buffers[2].buffer.data(), job_table.data(), job_table.size() * sizeof(glm::ivec4));
    buffers[2].buffer.flush(0, job_table.size() * sizeof(glm::ivec4));
    auto* src = static_cast<glm::vec4*>(buffers[3].buffer.data());
    auto* anc = static_cast<glm::mat4*>(buffers[4].buffer.data());
    for (size_t c = 0; c < chunk.size(); ++c) {
      const Resolved& r = resolved[chunk[c]];
      glm::vec4* s = src + src_base[c] * CS_TRANSFORM_SLOTS;
      for (int f = r.first; f < r.first + r.count; ++f) {
        for (const Transform& t : r.source->frame(f)) {
          *s++ = glm::vec4(t.translation, 0.0f);
          *s++ = q4(t.rotation);
          *s++ = glm::vec4(t.scale, 0.0f);
        }
        anc[anc_base[c] + (f - r.first)] = r.source->ancestor_world[f];
      }
    }
    buffers[3].buffer.flush(0, src_transforms * kTransformBytes);
    buffers[4].buffer.flush(0, anc_count * sizeof(glm::mat4));
    if (!plant.empty()) {
      std::memcpy(buffers[6].buffer.data(), plant.data(), plant.size() * sizeof(glm::vec4));
      buffers[6].buffer.flush(0, plant.size() * sizeof(glm::vec4));
    }

    // Per run of jobs of one kernel variant (make_batch sorted the chunk by variant), its
    // workgroups in passes of at most per_pass.
    std::vector<Pass> passes;
    for (size_t c = 0; c < chunk.size();) {
      const int features = job_features(resolved[chunk[c]]);
      const long long run_first = job_table[CS_JOB_SLOTS * c].w;
      size_t e = c;
      while (e < chunk.size() && job_features(resolved[chunk[e]]) == features) ++e;
      const long long run_end = e < chunk.size() ? job_table[CS_JOB_SLOTS * e].w : groups;
      for (long long first = run_first; first < run_end; first += per_pass) {
        const long long n = std::min(per_pass, run_end - first);
        passes.push_back(
            {Push{static_cast<std::int32_t>(chunk.size()), static_cast<std::int32_t>(first), static_cast<std::int32_t>(n), 0}, features});
      }
      c = e;
    }
    stats.passes += static_cast<int>(passes.size());
    stats.submissions += 1;
    stats.upload_ms += ms_since(t0);
    return passes;
  }

  void collect_chunk(const std::vector<Resolved>& resolved, const std::vector<size_t>& chunk, std::vector<DenseClip>& out) {
    const auto t0 = Clock::now();
    const auto* data = static_cast<const glm::vec4*>(buffers[5].buffer.data());
    VkDeviceSize total = 0;
    for (size_t c = 0; c < chunk.size(); ++c)
      total = std::max(total, out_base[c] + static_cast<VkDeviceSize>(resolved[chunk[c]].count) * out[chunk[c]].joints);
    buffers[5].buffer.invalidate(0, total * kTransformBytes);
    for (size_t c = 0; c < chunk.size(); ++c) {
      DenseClip& o = out[chunk[c]];
      const glm::vec4* v = data + out_base[c] * CS_TRANSFORM_SLOTS;
      for (Transform& t : o.local) {
        t.translation = glm::vec3(v[0]);
        t.rotation = glm::quat(v[1].w, v[1].x, v[1].y, v[1].z);
        t.scale = glm::vec3(v[2]);
        v += CS_TRANSFORM_SLOTS;
      }
    }
    stats.download_ms += ms_since(t0);
  }
};

namespace {

// The public functions return Results: every Error raised inside (a Vulkan failure, a bad job) is
// caught at this boundary, and so is a failed allocation.
template <class Fn>
auto guarded(const char* what, Fn&& fn) -> Result<decltype(fn())> {
  try {
    return fn();
  } catch (const Error& e) {
    return e;
  } catch (const std::bad_alloc&) {
    return Error(std::string(what) + ": out of host memory", ErrorCode::kLimit);
  }
}

template <class Fn>
Status guarded_status(const char* what, Fn&& fn) {
  return guarded(what, [&] {
    fn();
    return std::monostate{};
  });
}

}  // namespace

VulkanRetargeter::VulkanRetargeter(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
VulkanRetargeter::VulkanRetargeter(VulkanRetargeter&&) noexcept = default;
VulkanRetargeter& VulkanRetargeter::operator=(VulkanRetargeter&&) noexcept = default;
VulkanRetargeter::~VulkanRetargeter() = default;

Result<VulkanRetargeter> VulkanRetargeter::create(Context& context, RetargeterOptions options) {
  return guarded("VulkanRetargeter::create", [&] { return VulkanRetargeter(std::make_unique<Impl>(context, std::move(options))); });
}

Result<int> VulkanRetargeter::add_plan(const RetargetPlan& plan) {
  return guarded("VulkanRetargeter::add_plan", [&] { return impl_->add_plan(plan); });
}
Status VulkanRetargeter::clear_plans() {
  return guarded_status("VulkanRetargeter::clear_plans", [&] { impl_->clear_plans(); });
}
int VulkanRetargeter::plan_count() const { return static_cast<int>(impl_->plans.size()); }
bool VulkanRetargeter::on_gpu(int plan) const {
  return plan >= 0 && plan < plan_count() && impl_->plans[static_cast<size_t>(plan)].gpu;
}
const std::string& VulkanRetargeter::fallback_reason(int plan) const {
  static const std::string unknown = "no such plan";
  return plan >= 0 && plan < plan_count() ? impl_->plans[static_cast<size_t>(plan)].reason : unknown;
}
Result<std::vector<DenseClip>> VulkanRetargeter::run(const std::vector<Job>& jobs) {
  return guarded("VulkanRetargeter::run", [&] { return impl_->run(jobs); });
}
Status VulkanRetargeter::stage(const std::vector<Job>& jobs) {
  return guarded_status("VulkanRetargeter::stage", [&] { impl_->stage(jobs, nullptr); });
}
Status VulkanRetargeter::stage(const std::vector<Job>& jobs, const HostOutput& output) {
  return guarded_status("VulkanRetargeter::stage", [&] { impl_->stage(jobs, &output); });
}
Result<VkDeviceSize> VulkanRetargeter::output_bytes(const std::vector<Job>& jobs) const {
  return guarded("VulkanRetargeter::output_bytes", [&] { return impl_->output_bytes(jobs); });
}
Status VulkanRetargeter::record(VkCommandBuffer command_buffer) const {
  return guarded_status("VulkanRetargeter::record", [&] { impl_->record(command_buffer); });
}
Result<std::vector<DenseClip>> VulkanRetargeter::collect() {
  return guarded("VulkanRetargeter::collect", [&] { return impl_->collect(); });
}
const RunStats& VulkanRetargeter::last_run() const { return impl_->stats; }
const std::vector<std::string>& VulkanRetargeter::notes() const { return impl_->notes; }

}  // namespace chainshift::gpu
