"""The README's gallery: every picture is committed and made by the command written under it, which is the
command docs/make_gallery.sh runs (so remaking the gallery remakes what the README shows)."""
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def gallery_cells():
    text = open(os.path.join(ROOT, "README.md")).read()
    section = text.split("## Gallery", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"!\[[^\]]*\]\((docs/gallery/[^)]+\.png)\) `([^`]+)`", section)


def normalised(cmd):
    """A README command in the script's words: `run` is `warpsph run ... --device cpu --quiet --overwrite`."""
    cmd = cmd.replace("warpsph run ", "run ").replace(" --device cpu", "").replace("docs/gallery/", "$G/")
    return " ".join(cmd.split())


def test_every_gallery_picture_exists_and_is_made_by_the_script():
    cells = gallery_cells()
    assert len(cells) >= 12, cells
    script = [" ".join(line.split()) for line in open(os.path.join(ROOT, "docs", "make_gallery.sh"))
              if line.startswith("run ")]
    for png, cmd in cells:
        assert os.path.getsize(os.path.join(ROOT, png)) > 10_000, png
        assert png in cmd, (png, cmd)  # the command writes the picture shown
        assert normalised(cmd) in script, f"README command for {png} is not in docs/make_gallery.sh: {cmd}"
    made = {m for line in script for m in re.findall(r"\$G/([\w.-]+\.png)", line)}
    assert made == {os.path.basename(p) for p, _ in cells}, "make_gallery.sh makes pictures the README does not show"
