<scene version="3.0.0">
    <!-- Default scene of the adaptive-sampling experiment, after the paper's Fig. 8: a
         thin-lens camera focused on the red sphere (the near sphere and the far box are
         blurred), a small spherical area light (soft shadows), a checkerboard in the focal
         plane (sharp texture edges to antialias), and large easy regions: the sky and a
         plain, smoothly lit table top. One camera sample uses exactly six dimensions:
         pixel (2D), lens (2D), light (2D), as in the paper. -->
    <default name="res" value="512"/>
    <default name="spp" value="64"/>

    <!-- One light sample per camera sample, no BSDF sample: the paper's 6D setting. -->
    <integrator type="direct">
        <integer name="emitter_samples" value="1"/>
        <integer name="bsdf_samples" value="0"/>
    </integrator>

    <sensor type="thinlens">
        <float name="fov" value="38"/>
        <float name="aperture_radius" value="0.12"/>
        <float name="focus_distance" value="6.0"/>
        <transform name="to_world">
            <lookat origin="0, 1.9, 6" target="0, 0.5, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <string name="pixel_format" value="rgb"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <!-- A spherical light is sampled by solid angle (a cone), so unshadowed points see an
         almost constant integrand (smooth lighting) while its size gives soft shadows. -->
    <shape type="sphere" id="light">
        <point name="center" x="-1.8" y="5.5" z="2"/>
        <float name="radius" value="0.14"/>
        <emitter type="area"><rgb name="radiance" value="1220"/></emitter>
    </shape>

    <!-- Backdrop: an evenly glowing panel behind the table, like a studio's lit backdrop.
         Its emitter has sampling weight 0, so the direct integrator never picks it as a
         light: it only shows where camera rays hit it, flat and noise-free however few
         samples a pixel takes (its black BSDF still gets a light sample, as any surface). -->
    <shape type="rectangle" id="backdrop">
        <transform name="to_world">
            <scale value="14"/>
            <translate z="-5.5"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
        <emitter type="area">
            <rgb name="radiance" value="0.42, 0.55, 0.75"/>
            <float name="sampling_weight" value="0"/>
        </emitter>
    </shape>

    <!-- Table top: plain and smoothly lit; its far edge is blurred by the lens. -->
    <shape type="rectangle" id="table">
        <transform name="to_world">
            <scale value="5"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.55, 0.52, 0.48"/></bsdf>
    </shape>

    <!-- Checkerboard in the focal plane: sharp edges and texture. -->
    <shape type="rectangle" id="board">
        <transform name="to_world">
            <scale x="1.3" y="1.3"/>
            <rotate x="1" angle="-90"/>
            <translate x="0.3" y="0.005" z="0.1"/>
        </transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.08"/>
                <rgb name="color1" value="0.8"/>
                <transform name="to_uv"><scale x="6" y="6"/></transform>
            </texture>
        </bsdf>
    </shape>

    <!-- In focus, glossy. -->
    <shape type="sphere" id="focus_sphere">
        <point name="center" x="0.3" y="0.55" z="0.1"/>
        <float name="radius" value="0.55"/>
        <bsdf type="roughplastic">
            <float name="alpha" value="0.2"/>
            <rgb name="diffuse_reflectance" value="0.7, 0.15, 0.1"/>
        </bsdf>
    </shape>
    <!-- Near the camera: strongly defocused. -->
    <shape type="sphere" id="near_sphere">
        <point name="center" x="-1.15" y="0.4" z="3.2"/>
        <float name="radius" value="0.4"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.15, 0.5, 0.2"/></bsdf>
    </shape>
    <!-- Behind the focal plane: defocused. -->
    <shape type="cube" id="far_cube">
        <transform name="to_world">
            <scale value="0.45"/>
            <rotate y="1" angle="35"/>
            <translate x="1.4" y="0.45" z="-2.2"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.7, 0.2"/></bsdf>
    </shape>
    <!-- A tall column far behind: blurred edges against the sky. -->
    <shape type="cylinder" id="far_column">
        <point name="p0" x="-1.5" y="0" z="-3"/>
        <point name="p1" x="-1.5" y="2.4" z="-3"/>
        <float name="radius" value="0.28"/>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.75, 0.75, 0.78"/></bsdf>
    </shape>
</scene>
