//! Running shaders through wgpu: one device per process, one pipeline per program.

use crate::emit::{emit, Shader, WORKGROUP};
use std::sync::{mpsc, Arc, OnceLock};
use std::time::{Duration, Instant};
use tcir::engine::{to_word, Engine, RunError};
use tcir::interp::Outputs;
use tcir::{Analyzed, Verified};

/// Why no device could be had, or a shader not built on it.
#[derive(Clone, Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter was found ({0}). wgpu needs a Vulkan, Metal or DirectX 12 driver; \
         on Debian or Ubuntu without a GPU, Mesa's CPU driver serves: \
         `apt-get install mesa-vulkan-drivers libvulkan1`"
    )]
    NoAdapter(String),
    #[error("the adapter `{adapter}` gave no device: {message}")]
    NoDevice { adapter: String, message: String },
    #[error(transparent)]
    Invalid(#[from] crate::InvalidShader),
    #[error("the device rejected the shader: {0}")]
    Rejected(String),
}

/// A wgpu device and queue, with the bind group layout every shader shares.
pub struct Gpu {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// The most bytes one storage binding may hold: a run longer than its columns allow
    /// goes in several dispatches.
    max_binding: u64,
}

impl std::fmt::Debug for Gpu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Gpu").field("adapter", &self.info.name).field("backend", &self.info.backend).finish()
    }
}

impl Gpu {
    /// The process's device, made on first use (the first adapter wgpu offers, preferring
    /// a discrete GPU; `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` choose another).
    pub fn shared() -> Result<Arc<Gpu>, GpuError> {
        static SHARED: OnceLock<Result<Arc<Gpu>, GpuError>> = OnceLock::new();
        SHARED.get_or_init(|| Gpu::new().map(Arc::new)).clone()
    }

    /// A new device.
    pub fn new() -> Result<Gpu, GpuError> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let instance = wgpu::Instance::new(desc);
        let options = wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        };
        let adapter = pollster::block_on(instance.request_adapter(&options))
            .map_err(|e| GpuError::NoAdapter(e.to_string()))?;
        let info = adapter.get_info();
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tcasm"),
            required_limits: limits.clone(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::NoDevice { adapter: info.name.clone(), message: e.to_string() })?;
        // Errors are caught by error scopes around each use; one that escapes them is
        // dropped here rather than aborting the process.
        device.on_uncaptured_error(Arc::new(|_| {}));
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("tcasm columns"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("tcasm"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let max_binding = (limits.max_storage_buffer_binding_size as u64).min(limits.max_buffer_size);
        Ok(Gpu { device, queue, info, layout, pipeline_layout, max_binding })
    }

    /// The adapter's name and backend, as a user reads them.
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.info.name, self.info.backend, self.info.device_type)
    }

    /// Runs `f` with the device's validation and memory errors caught.
    fn scoped<T>(&self, f: impl FnOnce() -> T) -> Result<T, wgpu::Error> {
        let memory = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        let errors = [pollster::block_on(validation.pop()), pollster::block_on(memory.pop())];
        match errors.into_iter().flatten().next() {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }
}

/// A program compiled to a compute pipeline.
pub struct Kernel {
    gpu: Arc<Gpu>,
    pipeline: wgpu::ComputePipeline,
    program: Verified,
    shader: Shader,
    build_time: Duration,
}

impl std::fmt::Debug for Kernel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Kernel").field("program", &self.program.name).field("gpu", &self.gpu).finish()
    }
}

impl Kernel {
    /// Compiles `analyzed` on the process's device.
    pub fn compile(analyzed: &Analyzed) -> Result<Kernel, GpuError> {
        Kernel::compile_on(Gpu::shared()?, analyzed)
    }

    /// Compiles `analyzed` on `gpu`: builds the shader, validates it with naga, and builds
    /// its pipeline from the module.
    pub fn compile_on(gpu: Arc<Gpu>, analyzed: &Analyzed) -> Result<Kernel, GpuError> {
        let start = Instant::now();
        let shader = emit(analyzed)?;
        let module = shader.module.clone();
        Kernel::build(gpu, analyzed, shader, module, start)
    }

    /// Compiles `analyzed` from its shader's WGSL text as naga reads it back: what another
    /// engine that takes the text runs.
    pub fn compile_text(analyzed: &Analyzed) -> Result<Kernel, GpuError> {
        let start = Instant::now();
        let shader = emit(analyzed)?;
        let module = crate::validate(&shader.source)?;
        Kernel::build(Gpu::shared()?, analyzed, shader, module, start)
    }

    fn build(
        gpu: Arc<Gpu>,
        analyzed: &Analyzed,
        shader: Shader,
        module: naga::Module,
        start: Instant,
    ) -> Result<Kernel, GpuError> {
        let pipeline = gpu
            .scoped(|| {
                let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(&analyzed.program.name),
                    source: wgpu::ShaderSource::Naga(std::borrow::Cow::Owned(module)),
                });
                gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(&analyzed.program.name),
                    layout: Some(&gpu.pipeline_layout),
                    module: &module,
                    entry_point: Some("main"),
                    compilation_options: Default::default(),
                    cache: None,
                })
            })
            .map_err(|e| GpuError::Rejected(e.to_string()))?;
        Ok(Kernel { gpu, pipeline, program: analyzed.program.clone(), shader, build_time: start.elapsed() })
    }

    /// The shader it runs.
    pub fn shader(&self) -> &Shader {
        &self.shader
    }

    /// How long building and validating the shader and building the pipeline took.
    pub fn build_time(&self) -> Duration {
        self.build_time
    }

    /// The device it runs on.
    pub fn gpu(&self) -> &Gpu {
        &self.gpu
    }

    /// Runs one dispatch over `len` pixels of 32-bit columns (the input columns one after
    /// another in `inputs`); returns the output columns likewise.
    fn dispatch(&self, uniforms: &[u32], inputs: &[u32], len: usize) -> Result<Vec<u32>, DeviceError> {
        use wgpu::util::DeviceExt;
        let gpu = &*self.gpu;
        let device = &gpu.device;
        let out_bytes = (self.shader.outputs * len * 4).max(4) as u64;
        let (sender, receiver) = mpsc::channel();
        let readback = gpu.scoped(|| {
            let buffer = |label, contents: &[u32], usage| {
                let bytes: Vec<u8> = contents.iter().flat_map(|w| w.to_le_bytes()).collect();
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: &bytes,
                    usage,
                })
            };
            let uniform = buffer("tcasm uniforms", uniforms, wgpu::BufferUsages::UNIFORM);
            let padded_inputs: &[u32] = if inputs.is_empty() { &[0] } else { inputs };
            let input = buffer("tcasm inputs", padded_inputs, wgpu::BufferUsages::STORAGE);
            let output = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("tcasm outputs"),
                size: out_bytes,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let readback = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("tcasm readback"),
                size: out_bytes,
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &gpu.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: input.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: output.as_entire_binding() },
                ],
            });
            let (x, y) = grid(len);
            let mut encoder = device.create_command_encoder(&Default::default());
            {
                let mut pass = encoder.begin_compute_pass(&Default::default());
                pass.set_pipeline(&self.pipeline);
                pass.set_bind_group(0, &bind, &[]);
                pass.dispatch_workgroups(x, y, 1);
            }
            encoder.copy_buffer_to_buffer(&output, 0, &readback, 0, out_bytes);
            gpu.queue.submit([encoder.finish()]);
            readback.slice(..).map_async(wgpu::MapMode::Read, move |r| {
                let _ = sender.send(r);
            });
            readback
        })?;
        device.poll(wgpu::PollType::wait_indefinitely())?;
        receiver.recv().map_err(|_| DeviceError::Lost)??;
        let view = readback.slice(..).get_mapped_range()?;
        let words = view.chunks_exact(4).take(self.shader.outputs * len);
        Ok(words.map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect())
    }

    /// The most pixels one dispatch takes: every column must fit one storage binding.
    fn chunk(&self) -> usize {
        let columns = self.shader.inputs.max(self.shader.outputs).max(1) as u64;
        let by_binding = self.gpu.max_binding / (4 * columns);
        (by_binding as usize).clamp(WORKGROUP as usize, 1 << 24)
    }
}

/// Workgroups for `len` pixels, as x by y (each dimension at most 65,535), and so the row
/// stride the shader reads (`x` times the workgroup size).
fn grid(len: usize) -> (u32, u32) {
    let groups = len.div_ceil(WORKGROUP as usize).max(1);
    let x = groups.min(65_535);
    (x as u32, groups.div_ceil(x) as u32)
}

/// Why the device could not run a dispatch.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// The device refused a buffer or the dispatch (validation, memory).
    #[error(transparent)]
    Refused(#[from] wgpu::Error),
    #[error("waiting for the device: {0}")]
    Poll(#[from] wgpu::PollError),
    #[error("reading the results back: {0}")]
    Map(#[from] wgpu::BufferAsyncError),
    #[error("reading the results back: {0}")]
    View(#[from] wgpu::MapRangeError),
    /// The device dropped the read-back before answering.
    #[error("the device was lost before the results were read")]
    Lost,
}

impl Engine for Kernel {
    fn name(&self) -> &'static str {
        "wgsl"
    }

    fn program(&self) -> &Verified {
        &self.program
    }

    fn run(&self, params: &[i64], inputs: &[&[i64]], len: usize) -> Result<Outputs, RunError> {
        let p = &self.program;
        tcir::interp::check(p, params, inputs, len)?;
        let mut out = Outputs::empty(p, len);
        self.dispatch_chunks(
            params,
            len,
            |range, words| {
                words.extend(inputs.iter().flat_map(|c| c[range.clone()].iter().map(|&r| to_word(r))))
            },
            |k, _, words| out.extend_words(p, k, words.iter().copied()),
        )?;
        Ok(out)
    }

    fn run_words(
        &self,
        params: &[i64],
        inputs: &[&[u32]],
        outputs: &mut [&mut [u32]],
        len: usize,
    ) -> Result<(), RunError> {
        tcir::engine::check_words(&self.program, params, inputs, outputs, len)?;
        self.dispatch_chunks(
            params,
            len,
            |range, words| words.extend(inputs.iter().flat_map(|c| &c[range.clone()])),
            |k, range, words| outputs[k][range].copy_from_slice(words),
        )
    }
}

impl Kernel {
    /// Runs checked columns of `len` pixels in chunks the device's bindings hold: `gather`
    /// appends a chunk's input words (column after column), `scatter` takes each output's
    /// words of the chunk, in order.
    fn dispatch_chunks(
        &self,
        params: &[i64],
        len: usize,
        gather: impl Fn(std::ops::Range<usize>, &mut Vec<u32>),
        mut scatter: impl FnMut(usize, std::ops::Range<usize>, &[u32]),
    ) -> Result<(), RunError> {
        let p = &self.program;
        let chunk = self.chunk();
        let mut start = 0;
        let mut words = Vec::new();
        while start < len {
            let n = chunk.min(len - start);
            let (x, _) = grid(n);
            let mut uniforms = vec![n as u32, x * WORKGROUP, 0, 0];
            uniforms.extend(params.iter().map(|&r| to_word(r)));
            uniforms.resize(4 + 4 * p.params.len().div_ceil(4).max(1), 0);
            words.clear();
            gather(start..start + n, &mut words);
            let out = self.dispatch(&uniforms, &words, n).map_err(|e| RunError::engine("wgsl", e))?;
            for k in 0..p.outputs.len() {
                scatter(k, start..start + n, &out[k * n..(k + 1) * n]);
            }
            start += n;
        }
        Ok(())
    }
}
